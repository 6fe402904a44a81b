#!/bin/bash
# Hard starts of the relaxation (issue 13, docs/relax.md "Hard cases"): every run ends with a
# verdict in the summary that matches its exit status (0 converged, 3 not_converged,
# 4 unbounded_below, 5 degenerate_mesh), and the verdict is the right one:
#  - Schwarz P started at level 3 from the generator (kappa 0, mu 1, V = 1/2): converged, area
#    within 8e-3 of 2.345102884 (the coarse-to-fine path's level-3 error is 3.2e-3; before the
#    sliver watch this start stalled 7.6% above after 50 cycles);
#  - a jittered fine sphere (cube.fe relaxed three levels, 770 vertices, then every coordinate
#    moved randomly by up to 0.15 of an edge): converged with bending within 1% of 8 pi (the
#    level-3 discretisation error is 0.4%) in at most 6 cycles, the last ones with the gauge's
#    translations pinned (the path depends on round-off from cycle 2: main after the fused
#    kernels and the chain's Newton, cycles 1-2 end on line-search failures, a remesh makes 824
#    vertices, 5 cycles, 406 its, E 25.01656; each branch alone: 3 cycles, 205 its, 767
#    vertices, E 25.02515; the count also depends on the level-3 sphere to 1e-9, which the
#    translations' deflation moves); without the pins (docs/relax.md, "Translations") Newton crept along
#    translation-like moves and slid from 25.025 to a collapsed face;
#  - bending alone on a closed sphere with no constraint (dilation-invariant): converged, the
#    vertex count unchanged, bending within 1% of 8 pi;
#  - a flat sheet at mu < 0 without self-avoidance: the exactly flat sheet at kappa 1 is a stable
#    stationary point (the lowest mode kappa q^4 + mu q^2 > 0 at q = 2 pi): with the probe off,
#    converged and stable;
#    a bumpy sheet at kappa 0.01 (unstable at the cell scale): unbounded_below naming the tension;
#  - the flat sheet on both sides of L = 2 pi sqrt(kappa/|mu|) = 6.28 (kappa 1, mu -1): at L = 5 every
#    mode kappa q^4 + mu q^2 > 0 and the converged sheet is certified a minimum (exit 0); at L = 8
#    the modes q = 2 pi / 8 are negative (-0.236 in the continuum, 4 of them), the converged flat
#    sheet is a saddle, the escape along its lowest mode is taken and the run ends unbounded_below
#    naming the tension (exit 4), the area far above L^2;
#  - the paper-region helicoid (options/helicoid.opts): unbounded_below naming kappa_G > 0 on the
#    free edges and the negative line tension, and no cycle energy beyond 1e30;
#  - kappa_G > 0 with free edges: unbounded_below naming the gauss term;
#  - a mesh with a sliver (edge ratio 1e3): regularised and relaxed to the flat sheet (area 1);
#  - Schwarz P from the level-4 generator and from the same mesh imported as a .fe file: converged
#    with the input's 6,140 vertices (no net collapses) and the area within the coarse-to-fine
#    path's level-4 discretisation error without smoothing, 8.13e-4 (with it 4.3e-4; the fine start
#    reaches 4.7e-4), through the multilevel start (one coarse level of 1,535 vertices; on by
#    default here) and without it (-relax_multilevel off); and from the level-5 generator (24,572
#    vertices; main fc154fe did not converge in 7 minutes) through two coarse levels: converged
#    with its vertex count, the area within the coarse path's unsmoothed level-5 error 2.04e-4;
#  - the issue's jittered fine sphere (generator level 5, jitter 0.01, 10,242 vertices), with and
#    without the multilevel start: converged to the coarse path's energy within a tenth of the
#    level's discretisation error, with the input's vertex count and no creeping Newton cycle;
#  - the torus under bending through the coarse path: converged on its last level, a saddle of the
#    discretisation only (negative modes along which E falls within a fraction of an edge);
#  - SE's cube.fe under bending with remeshing on: converged, the remesh that raised E by 19% judged
#    after the cycle that follows it;
#  - the flat sheet at mu < 0 (a strict local minimum): unbounded_below by the fold probe, and
#    converged with -relax_unbounded_probe 0;
#  - two layers in contact at the start: degenerate_mesh (exit 5) naming the vertex.
set -u
exe=${1:?usage: relax_hard_cases.sh ERMORPH}
src=${ERM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fail=0
# run NAME WANT_VERDICT PYTHON_CHECK options...: the exit status must be the verdict's
run() {
  local name=$1 want=$2 check=$3; shift 3
  rm -f "$name.json"
  "$exe" "$@" -summary "$name.json" >"$name.log" 2>&1
  local rc=$?
  python3 - "$name" "$rc" "$want" "$check" <<'PY' || fail=1
import json, math, re, sys
name, rc, want, check = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
codes = {'converged': 0, 'not_converged': 3, 'unbounded_below': 4, 'degenerate_mesh': 5}
try:
    d = json.load(open(name + '.json'))
except (OSError, ValueError):
    print(f'FAIL {name}: exit {rc}, no summary'); sys.exit(1)
r = d['relax']
v = r['verdict']
log = open(name + '.log').read()
Es = [float(x) for x in re.findall(r'relax cycle .*?, E (\S+),', log)]
ok = v in want.split('|') and rc == codes.get(v, -1) and all(math.isfinite(E) and abs(E) < 1e30 for E in Es)
ok = ok and bool(eval(check, {'d': d, 'r': r, 'math': math, 're': re, 'log': log}))
print('ok  ' if ok else 'FAIL', f"{name}: {v} (exit {rc}; want {want}), {r['cycles']} cycles, {r['iterations']} its, "
      f"{d['vertices']} vertices, E {d['energy']['total']}, area {d['area']}: {r['verdict_detail']}")
sys.exit(0 if ok else 1)
PY
}
pi8=25.132741228718345
run schwarzp_fine converged "abs(d['area'] - 2.345102884) <= 8e-3 * 2.345102884" \
  -surface schwarzp -kappa 0 -kappa_G 0 -mu 1 -volume_fraction 0.5 -relax_refine 0 -relax_quiet
# one level finer, from the generator and as an imported file: the same minimum and the input's
# vertex count (main fc154fe collapsed 48 vertices in the remesh after a failed line search)
run schwarzp_fine4 converged "d['vertices'] == 6140 and abs(d['area'] - 2.345102884) <= 8.13e-4 * 2.345102884 and 'relax: multilevel start: 1 coarse levels' in log and 'abandoned' not in log" \
  -surface schwarzp -kappa 0 -kappa_G 0 -mu 1 -volume_fraction 0.5 -surface_refine 4 -relax_refine 0 -relax_progress_interval -1
run schwarzp_fine4_single converged "d['vertices'] == 6140 and abs(d['area'] - 2.345102884) <= 8.13e-4 * 2.345102884" \
  -surface schwarzp -kappa 0 -kappa_G 0 -mu 1 -volume_fraction 0.5 -surface_refine 4 -relax_refine 0 -relax_multilevel off -relax_quiet
"$exe" -surface schwarzp -surface_refine 4 -eval_only -mesh_out sp4.fe >/dev/null 2>&1 || { echo "FAIL exporting the level-4 Schwarz P"; fail=1; }
run schwarzp_imported4 converged "d['vertices'] == 6140 and abs(d['area'] - 2.345102884) <= 8.13e-4 * 2.345102884" \
  -mesh_file sp4.fe -kappa 0 -kappa_G 0 -mu 1 -volume_fraction 0.5 -relax_quiet
run schwarzp_fine5 converged "d['vertices'] == 24572 and abs(d['area'] - 2.345102884) <= 2.04e-4 * 2.345102884 and 'relax: multilevel start: 2 coarse levels' in log" \
  -surface schwarzp -kappa 0 -kappa_G 0 -mu 1 -volume_fraction 0.5 -surface_refine 5 -relax_refine 0 -relax_progress_interval -1

# the torus under bending (a Willmore torus, 4 pi^2 in the continuum, whose conformal modes are
# zero there): the coarse path's last level (14,336 vertices) had two negative modes (-0.0036) along
# the special conformal maps x, y. The relaxation's Moebius gauge pins them, and the saddle check
# removes them with the rotations (docs/stability.md), so it is a plain minimum; it keeps its
# vertices (main d3e761e escaped along them and crept for minutes while the remesh split
# 14,336 -> 25,723 vertices); E below 4 pi^2 by the level's discretisation error
run torus_conformal converged "d['vertices'] == 14336 and 0 < 4 * math.pi**2 - d['energy']['total'] <= 2e-3 * 4 * math.pi**2 and 'a minimum (' in log and 'within the mesh scale' not in log and 'Moebius invariant' in log and r['cycles'] <= 4" \
  -surface torus -surface_refine 2 -relax_refine 2 -kappa 1 -kappa_G 0 -relax_progress_interval -1
# a fine start of it (the level-4 generator, jitter 0.005; its volume is the target, so no
# multilevel start): the coarse path's energy within 4% of the level's discretisation error
# (4 pi^2 is 1.14e-3 above; main 6fcfdbb crept along the conformal maps to 39.39 and ran out of
# cycles), the input's vertices, at most three cycles; and the same through the multilevel start
run torus_fine4 converged "d['vertices'] == 14336 and abs(d['energy']['total'] - 39.4333520774) <= 4.5e-5 * 39.4333520774 and r['cycles'] <= 3 and 'multilevel start' not in log" \
  -surface torus -surface_refine 4 -surface_jitter 0.005 -kappa 1 -kappa_G 0 -relax_progress_interval -1
run torus_fine4_multilevel converged "d['vertices'] == 14336 and abs(d['energy']['total'] - 39.4333520774) <= 4.5e-5 * 39.4333520774 and r['cycles'] <= 3 and 'multilevel start: 2 coarse levels' in log" \
  -surface torus -surface_refine 4 -surface_jitter 0.005 -kappa 1 -kappa_G 0 -relax_multilevel on -relax_progress_interval -1

# SE's cube under bending with remeshing on: the remesh at 50 vertices raises E by 19% and the next
# cycle relaxes it below the energy before it (judged after that cycle, not at once)
run cube_remesh converged "abs(d['energy']['bending'] - 25.132741228718345) <= 1e-2 * 25.132741228718345 and 'the remesh is kept' in log" \
  -mesh_file "$src/tests/data/se/cube.fe" -kappa 1 -kappa_G 0 -relax_refine 3

"$exe" -mesh_file "$src/tests/data/se/cube.fe" -kappa 1 -kappa_G 0 -relax_refine 3 -relax_remesh 0 -relax_quiet \
  -mesh_out sphere3.fe >sphere3.log 2>&1 || { echo "FAIL making the level-3 sphere"; tail -3 sphere3.log; fail=1; }
awk 'BEGIN { srand(7) } /^vertices/ { s = 1; print; next } /^edges/ { s = 0 }
  { if (s && NF >= 4) for (k = 2; k <= 4; k++) $k += 0.3 * 0.09 * (rand() - 0.5); print }' sphere3.fe >jitter.fe
run sphere_jitter converged "abs(d['energy']['bending'] - $pi8) <= 1e-2 * $pi8 and r['cycles'] <= 6 and 'pinning the gauge' in log" \
  -mesh_file jitter.fe -kappa 1 -kappa_G 0 -relax_refine 0
# the issue's jittered fine sphere (10,242 vertices, jitter 0.01, about 0.3 of an edge): through
# the multilevel start (on by default for a closed body at a held volume; 640 and 2,560 vertices)
# the coarse path's minimum (E 25.1252324604) within a tenth of the level's discretisation error
# (8 pi is 3.0e-4 above), the input's vertex count, no Newton cycle creeping (main d3e761e:
# 153 s without the start, not converged with it)
run sphere_jitter5 converged "d['vertices'] == 10242 and abs(d['energy']['total'] - 25.1252324604) <= 3e-5 * 25.1252324604 and 'relax: multilevel start: 2 coarse levels' in log and r['iterations'] <= 40" \
  -surface sphere -surface_refine 5 -surface_jitter 0.01 -kappa 1 -kappa_G 0 -volume 3.5 -relax_progress_interval -1
# the same without the start: the gauge pinned from the first cycle (the Moebius gauge; on a
# sphere it pins only the translations), the same minimum (main d3e761e: 153 s, 200 iterations
# creeping)
run sphere_jitter5_single converged "d['vertices'] == 10242 and abs(d['energy']['total'] - 25.1252324604) <= 3e-5 * 25.1252324604 and 'Moebius invariant' in log and r['iterations'] <= 100" \
  -surface sphere -surface_refine 5 -surface_jitter 0.01 -kappa 1 -kappa_G 0 -volume 3.5 -relax_multilevel off -relax_progress_interval -1

run sphere_bending_free converged "d['vertices'] == 642 and abs(d['energy']['bending'] - $pi8) <= 1e-2 * $pi8 and 'invariant under dilation' in log" \
  -surface sphere -surface_refine 3 -kappa 1 -kappa_G 0 -mu 0 -relax_quiet

run flat_mu_negative_local converged "d['stability']['verdict'] == 'stable' and abs(d['energy']['total'] + 1) < 1e-12 and 'a minimum' in r['verdict_detail']" \
  -surface flat -surface_refine 4 -kappa 1 -kappa_G 0 -mu -1 -surface_jitter 0.01 -stability -relax_quiet -relax_unbounded_probe 0
# the same sheet with the probe (the default): E measured along a growing fold falls without limit
run flat_mu_negative unbounded_below "abs(d['area'] - 1) < 1e-12 and 'a fold along' in r['verdict_detail'] and 'tension, mu = -1 < 0' in r['verdict_detail'] and float(re.search(r'and \\S+ to (\\S+) \\(', r['verdict_detail']).group(1)) < -100" \
  -surface flat -surface_refine 4 -kappa 1 -kappa_G 0 -mu -1 -surface_jitter 0.01 -relax_quiet
# the probe on 2 ranks: the same verdict and numbers
mpiexec -n 2 "$exe" -surface flat -surface_refine 4 -kappa 1 -kappa_G 0 -mu -1 -surface_jitter 0.01 -relax_quiet -summary flat_np2.json >flat_np2.log 2>&1
python3 -c "
import json, sys
a, b = (json.load(open(f))['relax'] for f in ('flat_mu_negative.json', 'flat_np2.json'))
ok = a['verdict'] == b['verdict'] == 'unbounded_below' and a['verdict_detail'] == b['verdict_detail']
print('ok  ' if ok else 'FAIL', 'flat_mu_negative np2:', b['verdict'], b['verdict_detail'][:60])
sys.exit(0 if ok else 1)" || fail=1
run flat_mu_negative_L5 converged "abs(d['area'] - 25) < 1e-12 and 'a minimum' in r['verdict_detail']" \
  -surface flat -surface_refine 4 -surface_length 5 -kappa 1 -kappa_G 0 -mu -1 -surface_jitter 0.01 -relax_quiet -relax_unbounded_probe 0
run flat_mu_negative_L8 unbounded_below "'ended on a saddle (4 negative modes' in log and 'surface tension' in r['verdict_detail'] and d['area'] > 10 * 64" \
  -surface flat -surface_refine 4 -surface_length 8 -kappa 1 -kappa_G 0 -mu -1 -surface_jitter 0.01 -relax_quiet
"$exe" -surface flat -surface_refine 3 -eval_only -mesh_out flat.fe >/dev/null 2>&1
awk '/^vertices/{s=1;print;next} /^edges/{s=0} {if(s&&NF>=4){$4=0.02*sin(6.283185307*$2)*cos(6.283185307*$3)} print}' flat.fe >bumpy.fe
run flat_mu_negative_soft unbounded_below "'surface tension' in r['verdict_detail']" -mesh_file bumpy.fe -mu -1 -kappa 0.01 -relax_quiet

mkdir -p out/helicoid
run helicoid_paper unbounded_below "'kappa_G > 0 with free edges' in r['verdict_detail'] and 'negative line tension' in r['verdict_detail']" -options_file "$src/options/helicoid.opts" -stability 0 -vtu h.vtu

run gauss_free_edges unbounded_below "'kappa_G > 0' in r['verdict_detail']" \
  -surface helicoid -surface_refine 2 -kappa 0.1 -kappa_G 1 -gamma 0 -mu 0 -relax_quiet

# a sliver: one vertex moved to 1e-3 of an edge from its neighbour, on a bumpy sheet
awk '/^vertices/{s=1;print;next} /^edges/{s=0} {if(s&&NF>=4){if($2==0.375&&$3==0.375){$2=0.375+0.999*0.125} $4=0.02*sin(6.283185307*$2)*cos(6.283185307*$3)} print}' flat.fe >sliver.fe
grep -q "0.499875 0.375" sliver.fe || { echo "FAIL the sliver was not made"; fail=1; }
run sliver converged "abs(d['area'] - 1) < 1e-9 and 'regularised the mesh' in log" -mesh_file sliver.fe -mu 1 -kappa 1
# two layers 1e-7 apart under self-avoidance: degenerate_mesh (exit 5) naming the vertex, with a summary
python3 - "$src" <<'PY' || fail=1
import sys
lines = open('flat.fe').read().split('\n')
sec, v, e, f, head = None, [], [], [], []
for l in lines:
    t = l.strip()
    if t in ('vertices', 'edges', 'faces', 'read'): sec = t; continue
    if sec is None: head.append(l)
    elif t and sec == 'vertices': v.append(t.split())
    elif t and sec == 'edges': e.append(t.split())
    elif t and sec == 'faces': f.append(t.split())
nv, ne, nf = len(v), len(e), len(f)
o = head + ['vertices'] + [' '.join(x) for x in v] + ['%d %s %s 1e-7' % (int(x[0]) + nv, x[1], x[2]) for x in v]
o += ['', 'edges'] + [' '.join(x) for x in e] + [' '.join([str(int(x[0]) + ne), str(int(x[1]) + nv), str(int(x[2]) + nv)] + x[3:]) for x in e]
o += ['', 'faces'] + [' '.join(x) for x in f]
o += [' '.join([str(int(x[0]) + nf)] + [('-' if y[0] == '-' else '') + str(abs(int(y)) + ne) for y in x[1:]]) for x in f]
open('contact.fe', 'w').write('\n'.join(o + ['', 'read', '']))
PY
run contact degenerate_mesh "'layers in contact' in r['verdict_detail']" -mesh_file contact.fe -B 1 -Delta 0.1 -kappa 1 -relax_quiet
exit $fail
