#!/bin/bash
# Broken mesh files must be refused: non-zero exit (not a signal), the expected message, no core
# dump, and no -summary file. Usage: bad_inputs.sh /path/to/ermorph
set -u
exe=${1:?usage: bad_inputs.sh ERMORPH_BINARY}
case $exe in /*) ;; *) exe=$(pwd)/$exe ;; esac
[ -x "$exe" ] || { echo "FAIL: $exe is not an executable"; exit 1; }
here=$(cd "$(dirname "$0")" && pwd)
data=${ERM_TEST_DATA:-$here/../data}
se=${ERM_TEST_DATA:-$here/../data}/se
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1

# file (relative to tests/data, se: for the Surface Evolver examples in tests/data/se, work: for
# the non-regular files made below) -> fragment.
# Kept in step with TestRefused() in tests/unit/test_io_fe.c.
cases=(
  "bad/nonmanifold_edge.fe|nonmanifold_edge.fe:9: edge 1 is shared by 3 faces (1, 2, 3): edges shared by three or more faces are junctions"
  "bad/bowtie.fe|vertex 1 is non-manifold"
  "bad/orientation.fe|have inconsistent orientation"
  "bad/degenerate.fe|is degenerate: its area is zero"
  "bad/duplicate.fe|face 2 duplicates face 1"
  "bad/vertex_range.fe|vertex_range.fe:9: edge 3 refers to vertex 9, which is not defined"
  "bad/wraps_open.fe|wraps_open.fe:16: face 1: edge wraps do not close up (sum -1 0 0)"
  "bad/nan.fe|nan.fe:4: vertex 2 has a NaN or Inf coordinate"
  "bad/period_zero.fe|period_zero.fe:3: period 2 is (0, 0, 0): periods must be finite and positive"
  "bad/period_skew.fe|non-orthorhombic periods are not supported"
  "bad/constraint.fe|constraint.fe:2: 'constraint' not supported (also line 5)"
  "bad/loop_open.fe|loop_open.fe:12: face 1: edge 3 does not start where edge 2 ends"
  "bad/body_sides.fe|body_sides.fe:17: faces 1 and 3 meet but do not separate the same bodies"
  "bad/boundary_surface.fe|boundary_surface.fe:2: boundary 1 has 2 parameters: ermorph's boundaries are wires"
  "bad/vertex_range.off|vertex_range.off:6: face 0 refers to vertex 7, out of range 0..2"
  "bad/nan.off|nan.off:5: vertex 1 has a NaN or Inf coordinate"
  "bad/header.off|header.off:1: expected the header 'OFF'"
  "bad/truncated.off|the file ends after 1 of 2 faces"
  "bad/id_range.fe|id_range.fe:4: '2147483648' is out of range for a vertex number"
  "bad/unsupported.fe|unsupported.fe:27: 'density' not supported"
  "bad/index_range.off|index_range.off:7: face 0 refers to vertex 4294967296, out of range 0..2"
  "bad/count_range.off|count_range.off:2: the number of vertices is 9223372036854775807, out of range"
  "bad/face_size.off|face_size.off:7: face 0 announces 2000000000 vertices, more than its line holds"
  "work:dir.fe|dir.fe: it is a directory"
  "work:dir.off|dir.off: it is a directory"
  "work:dir.h5|dir.h5: it is a directory"
  "work:fifo.fe|fifo.fe: it is a pipe"
  "se:octa.fe|octa.fe:28: edge 13 is shared by 4 faces (1, 4, 5, ...), and so are 5 more edges"
  "se:twointor.fe|twointor.fe:27: edge 1 is shared by 3 faces (1, 5, 11), and so are 23 more edges"
  "bad/catbody_sliding.fe|catbody_sliding.fe:65: the body is bounded by an open surface whose boundary moves (vertex 1 is on a boundary edge and not fixed)"
)

work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work" || exit 1
# inputs that are not regular files: refused by name, and a pipe without a writer must not block
mkdir dir.fe dir.off dir.h5 && mkfifo fifo.fe || exit 1
ulimit -c unlimited 2>/dev/null || true
fail=0
n=0
for c in "${cases[@]}"; do
  file=${c%%|*}
  frag=${c#*|}
  case $file in
    se:*) path=$se/${file#se:} ;;
    work:*) path=$work/${file#work:} ;;
    *) path=$data/$file ;;
  esac
  if [ ! -e "$path" ]; then
    echo "FAIL $file: test input $path is missing"
    fail=$((fail + 1))
    continue
  fi
  n=$((n + 1))
  rm -f out.json core core.*
  "$exe" -mesh_file "$path" -summary out.json >log 2>&1
  rc=$?
  why=""
  if [ $rc -eq 0 ]; then why="exit code 0"; fi
  if [ $rc -ge 128 ]; then why="killed by signal $((rc - 128))"; fi
  if ! grep -qF -- "$frag" log; then why="${why:+$why; }output lacks '$frag'"; fi
  if compgen -G "core*" >/dev/null; then why="${why:+$why; }core dump"; fi
  if [ -e out.json ]; then why="${why:+$why; }wrote the summary of an invalid mesh"; fi
  if [ -n "$why" ]; then
    echo "FAIL $file: $why"
    sed 's/^/    /' log | head -20
    fail=$((fail + 1))
  else
    echo "ok   $file (exit $rc): $frag"
  fi
done
echo "bad_inputs: $n files, $fail failed"
[ $fail -eq 0 ]
