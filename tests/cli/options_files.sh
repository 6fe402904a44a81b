#!/bin/bash
# Every shipped options file (options/*.opts but the phase-diagram ones, which tests/cli/diagram_*.sh
# run) from a working directory outside the repository, as a user of a fresh clone runs it. Each
# file declares its outcome in a "# exit: N [N ...]" line; the run must end with one of those exit
# codes, the matching relax.verdict (0 converged, 3 not_converged, 4 unbounded_below,
# 5 degenerate_mesh) and its one plain verdict line. Numbers the headers promise are checked too.
# Input paths in an options file are relative to the file (sphere.opts names ../tests/data/se/cube.fe):
# it runs given by an absolute path, by a relative one from another directory, and from its own
# directory; a path given on the command line stays relative to the working directory.
set -u
exe=${1:?usage: options_files.sh ERMORPH}
src=${ERM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
fail=0
declare -A verdict_of=([0]=converged [3]=not_converged [4]=unbounded_below [5]=degenerate_mesh)
declare -A lead_of=([0]="relaxation converged:" [3]="relaxation NOT converged:" [4]="the energy is unbounded below:" [5]="the mesh degenerated:")
for f in "$src"/options/*.opts; do
  name=$(basename "$f" .opts)
  case $name in diagram_*) continue ;; esac
  want=$(sed -n 's/^# *exit: *//p' "$f")
  if [ -z "$want" ]; then echo "FAIL $name: no '# exit:' line"; fail=1; continue; fi
  mkdir -p "$work/$name"; cd "$work/$name" || exit 1
  rc=0; timeout 300 "$exe" -options_file "$f" -summary s.json -relax_quiet >log 2>&1 || rc=$?
  v=$(python3 -c "import json;print(json.load(open('s.json'))['relax']['verdict'])" 2>/dev/null || echo none)
  if [[ " $want " != *" $rc "* ]]; then echo "FAIL $name: exit $rc, want one of {$want}; verdict $v"; tail -3 log; fail=1
  elif [ "$v" != "${verdict_of[$rc]:-?}" ]; then echo "FAIL $name: exit $rc with verdict $v"; fail=1
  elif [ "$(grep -c "^ermorph: ${lead_of[$rc]}" log)" != 1 ]; then echo "FAIL $name: no single verdict line '${lead_of[$rc]}'"; fail=1
  else echo "ok   $name: exit $rc, $v"; fi
done
# the numbers the headers state
cd "$work" || exit 1
python3 - <<'PY' || fail=1
import json, math
bad = 0
def check(name, ok, what):
    global bad
    print(("ok   " if ok else "FAIL ") + name + ": " + what)
    bad += not ok
def s(n): return json.load(open(f"{n}/s.json"))
d = s("nematic"); check("nematic", abs(d["energy"]["total"] + 4) < 1e-12 and d["stability"]["negative_modes"] == 0, f"E {d['energy']['total']} (-4), negative modes {d['stability']['negative_modes']}")
d = s("saddle"); check("saddle", abs(d["energy"]["total"] - 7.876531) < 1e-5 and d["stability"]["stable"], f"E {d['energy']['total']} (7.876531), stable {d['stability']['stable']}")
d = s("yjunction"); check("yjunction", abs(d["energy"]["total"] - 2.190649) < 1e-5 and d["stability"]["stable"], f"E {d['energy']['total']} (2.190649), stable {d['stability']['stable']}")
d = s("sphere"); b = d["energy"]["bending"]; check("sphere", d["vertices"] == 3074 and abs(b / (8 * math.pi) - 1) < 2e-3, f"{d['vertices']} vertices, bending {b} ({b / (8 * math.pi) - 1:+.2e} of 8 pi)")
raise SystemExit(bad)
PY
# sphere.opts by a relative path from another directory, and from its own directory
mkdir -p "$work/a/b"; cd "$work/a/b" || exit 1
rel=$(python3 -c "import os,sys;print(os.path.relpath(sys.argv[1]))" "$src/options/sphere.opts")
if "$exe" -options_file "$rel" -relax_refine 0 -summary s.json -vtu s.vtu -relax_quiet >log 2>&1; then echo "ok   sphere.opts as $rel"
else echo "FAIL sphere.opts as $rel"; tail -3 log; fail=1; fi
cd "$src/options" || exit 1
if "$exe" -options_file sphere.opts -relax_refine 0 -summary "$work/o.json" -vtu "$work/o.vtu" -relax_quiet >"$work/log" 2>&1; then echo "ok   sphere.opts from options/"
else echo "FAIL sphere.opts from options/"; tail -3 "$work/log"; fail=1; fi
# a -mesh_file on the command line is the user's, relative to the working directory
mkdir -p "$work/c"; cd "$work/c" || exit 1
cp "$src/tests/data/se/cube.fe" mine.fe
if "$exe" -options_file "$src/options/sphere.opts" -mesh_file mine.fe -relax_refine 0 -summary s.json -vtu s.vtu -relax_quiet >log 2>&1; then echo "ok   -mesh_file mine.fe on the command line, after the options file"
else echo "FAIL -mesh_file mine.fe on the command line"; tail -3 log; fail=1; fi
rc=0; "$exe" -options_file "$src/options/sphere.opts" -mesh_file nothere.fe -summary s.json -vtu s.vtu >log 2>&1 || rc=$?
if [ $rc = 1 ] && grep -q "Cannot open mesh file nothere.fe" log; then echo "ok   a missing command-line -mesh_file is named as given (exit 1)"
else echo "FAIL missing command-line mesh: exit $rc"; cat log; fail=1; fi
exit $fail
