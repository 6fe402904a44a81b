#!/bin/bash
# A droplet under tension mu > 0 with no volume constraint has no minimum at finite size (bending
# and gauss are scale-invariant, mu A falls with the size): the run must end degenerate_mesh
# (exit 5) with one line saying the surface shrinks to a point and how to hold it, never converged
# and never "stalled without moving" (issue 13; docs/relax.md, "Verdicts").
#  - level 1 (42 vertices): Newton contracts it to a point in cycle 1 (area < 1e-6 of its start);
#  - level 2 (162 vertices): TAO converges on a small sphere (the normal gauge's stationary point,
#    R 0.046); the shape scaled by 1/2 has a lower E (shrink probe);
#  - level 3 (642 vertices): cycle 1 stops on a sliver, and after the regularisation the line
#    search finds no descent along the gauge (a stall without moving); the probe runs there too;
#  - the same on 2 ranks, and the converged droplet with -volume_keep (exit 0) as the control.
set -u
exe=${1:?usage: relax_shrink.sh ERMORPH}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
fail=0
run() { # name, want exit, want detail fragment, launcher..., -- options...
  local name=$1 want=$2 frag=$3; shift 3
  rm -f s.json
  rc=0; timeout 120 "$@" -phase droplet -mu 0.5 -gamma 1 -relax_quiet -summary s.json >log 2>&1 || rc=$?
  if python3 - "$rc" "$want" "$frag" "$name" <<'PY'; then :; else fail=1; tail -4 log; fi
import json, sys
rc, want, frag, name = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], sys.argv[4]
d = json.load(open("s.json"))["relax"]
lines = [l for l in open("log") if l.startswith("ermorph: the mesh degenerated:") or l.startswith("ermorph: relaxation")]
ok = rc == want and frag in d["verdict_detail"] and len(lines) == 1 and (want != 5 or "-volume_keep" in lines[0])
print(("ok   " if ok else "FAIL ") + f"{name}: exit {rc} (want {want}), {d['verdict']}: {d['verdict_detail'][:110]}")
raise SystemExit(0 if ok else 1)
PY
}
run level1 5 "shrank to a point" "$exe" -phase_refine 1
run level2 5 "shrinks to a point" "$exe" -phase_refine 2
run level3 5 "shrinks to a point" "$exe" -phase_refine 3
run level2_np2 5 "shrinks to a point" mpiexec -n 2 "$exe" -phase_refine 2
run volume_keep 0 "a stationary point" "$exe" -phase_refine 2 -volume_keep
exit $fail
