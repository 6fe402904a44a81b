#!/bin/bash
# The rigid translations in Newton's tangent-space preconditioner (issue 13; docs/relax.md, "Newton
# at fixed volume"). Schwarz P from the level-3 generator (tension, volume fraction 1/2, periodic:
# nothing fixes the translations):
#  - with the translations deflated (default), the converged end's factorisations are all restricted
#    to the tangent space (no "plain factorisation" or "K is shifted" in the last cycle; the first
#    with the translations deflated, later ones without once they turn positive), the last
#    cycle takes at most 8 Newton iterations (main efc5e46: 59, creeping on the shifted plain
#    factorisation), and the area is within 8e-3 of the minimal surface's 2.345102884;
#  - without (-relax_newton_deflate_translations 0) the same state's first factorisation has
#    exactly 3 negative pivots on the tangent space (the Haynsworth count), the translations;
#  - the deflated run ends no higher (the paths part in cycle 2, whose first step is restricted:
#    E 2.349850 against 2.350170), with the same vertex count.
set -u
exe=${1:?usage: relax_translations.sh ERMORPH}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
base=(-surface schwarzp -kappa 0 -kappa_G 0 -mu 1 -volume_fraction 0.5 -relax_refine 0 -info :pc)
timeout 120 "$exe" "${base[@]}" -summary on.json >on.log 2>&1 || { echo "FAIL deflated run: exit $?"; tail -3 on.log; exit 1; }
timeout 120 "$exe" "${base[@]}" -relax_newton_deflate_translations 0 -summary off.json >off.log 2>&1 || { echo "FAIL undeflated run: exit $?"; tail -3 off.log; exit 1; }
python3 - <<'PY'
import json, re, sys
fail = 0
def cycles(log):
    # the preconditioner lines of each cycle (a cycle's summary line follows its solves)
    out, cur = [], []
    for line in open(log):
        if 'Newton preconditioner' in line: cur.append(line)
        m = re.search(r'relax cycle +(\d+) level .*?: (\d+) vertices, E (\S+), \|g\| (\S+) \((\S+) x goal\)', line)
        if m: out.append((int(m[1]), float(m[5]), cur)); cur = []
    return out
on, off = json.load(open('on.json')), json.load(open('off.json'))
con, coff = cycles('on.log'), cycles('off.log')
last = con[-1][2]
checks = [
    ('deflated run converged', on['relax']['verdict'] == 'converged'),
    ('undeflated run converged', off['relax']['verdict'] == 'converged'),
    ('last cycle restricted throughout, the translations deflated at its start',
     bool(last) and all('restricted to the tangent space' in l for l in last) and 'translations deflated 3' in last[0]),
    ('last cycle <= 8 factorisations', len(last) <= 8),
    ('area error <= 8e-3 (issue 13)', abs(on['area'] - 2.345102884) <= 8e-3 * 2.345102884),
    ('no higher than without deflation', on['energy']['total'] <= off['energy']['total'] * (1 + 1e-9)
     and on['vertices'] == off['vertices']),
]
# the undeflated run's last cycle starts at the state the count is taken at: 3 negative pivots
m = re.search(r'negative pivots (\d+), positive Schur pivots (\d+)', coff[-1][2][0]) if coff[-1][2] else None
checks.append(('3 translation pivots without deflation', bool(m) and int(m[1]) + int(m[2]) - 1 == 3))
for name, ok in checks:
    print(('ok   ' if ok else 'FAIL ') + name)
    fail |= not ok
print(f"deflated: {on['relax']['cycles']} cycles, {on['relax']['iterations']} its, last cycle {len(last)} factorisations, "
      f"|g|/goal {con[-1][1]:.3g}, E {on['energy']['total']}; undeflated: {off['relax']['iterations']} its, "
      f"last cycle {len(coff[-1][2])} factorisations, first count line: {coff[-1][2][0].strip() if coff[-1][2] else None}")
sys.exit(1 if fail else 0)
PY
