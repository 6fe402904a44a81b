#!/bin/bash
# Regression for the helicoid crash (docs/phases.md): options/helicoid.opts (mu = -0.5, gamma = -2,
# self-avoidance on) at level 0 with a refinement, Newton (nls). Wild trial points of the line
# search create self-avoidance contacts, which add nonzeros to the Hessian H within a cycle; the
# relaxation then reused the symbolic product B^T H B made for the old pattern (MatPtAP
# MAT_REUSE_MATRIX): out-of-range reads (SIGSEGV / heap corruption after the refinement). Also,
# faces stretched over several periods at such points were registered in (extent/w)^3 cell-list
# bins (seconds per evaluation). Checked: the run ends normally, the pattern-change path was taken
# (-info line), the rejected wild points were reported, and the summary energy is finite.
set -u
exe=${1:?usage: phase_helicoid_paper.sh ERMORPH}
src=${ERM_SOURCE_DIR:?}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
grep -v -e '^-stability' -e '^-summary' -e '^-vtu' -e '^-tao_ls_type' "$src/options/helicoid.opts" > h.opts
timeout 120 "$exe" -options_file h.opts -phase_refine 0 -relax_refine 1 -relax_cycles 4 -relax_cycle_its 50 \
  -summary h.json -info >log 2>&1; rc=$?
# four cycles do not converge these parameters: the verdict says so and the exit status is 3 or 4
[ $rc -eq 3 ] || [ $rc -eq 4 ] || { echo "FAIL run (exit $rc, want 3 or 4)"; grep -v '^\[0\]' log | tail -8; exit 1; }
n=$(grep -c "the Hessian's nonzero pattern changed: new symbolic product" log)
w=$(grep -c 'more than the cell period' log)
python3 - "$n" "$w" <<'PY'
import json, math, sys
n, w = int(sys.argv[1]), int(sys.argv[2])
d = json.load(open('h.json'))
E = d['energy']['total']
ok = n > 0 and math.isfinite(E) and d['relax']['cycles'] >= 2 and d['relax']['refine_level'] == 1 and d['relax']['verdict'] in ('not_converged', 'unbounded_below')
print('ok  ' if ok else 'FAIL', f"helicoid (paper parameters): {d['relax']['cycles']} cycles, level {d['relax']['refine_level']}, E {E:.6g}, "
      f"reason {d['relax']['reason']}; Hessian pattern changed within a cycle {n} times; {w} wild trial points rejected")
raise SystemExit(0 if ok else 1)
PY
