#!/bin/bash
# Output targets that are not plain files (README, "Outputs"):
#  - a character device (-summary, -vtu, -mesh_out, -stability_csv) is written through and stays a
#    device; a FIFO is written through (its reader gets the JSON) and stays a FIFO;
#  - a symlink stays a link and its target gets the output, also when the target does not exist yet;
#  - a directory, and an HDF5 checkpoint aimed at a device, are refused (exit 1) with the reason.
set -u
exe=${1:?usage: output_paths.sh ERMORPH}
case $exe in /*) ;; *) exe=$(pwd)/$exe ;; esac
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
fail=0
run=(-surface sphere -surface_refine 1 -eval_only)
bad() { echo "FAIL $*"; sed 's/^/    /' log | head -8; fail=1; }

if mknod null.off c 1 3 2>/dev/null; then
  timeout 60 "$exe" "${run[@]}" -stability -summary null.off -vtu null.off -mesh_out null.off -stability_csv null.off >log 2>&1; rc=$?
  if [ $rc -eq 0 ] && [ -c null.off ]; then echo "ok   a character device is written through and stays a device"
  else bad "character device: exit $rc, $(stat -c %F null.off)"; fi
  timeout 60 "$exe" "${run[@]}" -checkpoint null.off >log 2>&1; rc=$?
  if [ $rc -eq 1 ] && [ -c null.off ] && grep -q "needs a regular file" log; then echo "ok   a checkpoint to a device is refused: $(grep error: log)"
  else bad "checkpoint to a device: exit $rc, $(stat -c %F null.off)"; fi
else
  echo "note: mknod is not permitted here; the device cases are left out"
fi

mkfifo pipe.json
timeout 30 cat pipe.json >from_pipe.json &
reader=$!
timeout 60 "$exe" "${run[@]}" -summary pipe.json >log 2>&1; rc=$?
wait $reader
if [ $rc -eq 0 ] && [ -p pipe.json ] && python3 -c "import json; json.load(open('from_pipe.json'))['vertices']"; then echo "ok   a FIFO is written through (its reader got the summary) and stays a FIFO"
else bad "FIFO: exit $rc, $(stat -c %F pipe.json)"; fi

mkdir -p real
ln -s real/s.json link.json
ln -s real/new.json dangling.json
timeout 60 "$exe" "${run[@]}" -summary link.json -vtu dangling.json >log 2>&1; rc=$?
if [ $rc -eq 0 ] && [ -L link.json ] && [ -L dangling.json ] && python3 -c "import json; json.load(open('real/s.json'))" && grep -q "<VTKFile" real/new.json; then echo "ok   symlinks stay links; their targets (one new) get the outputs"
else bad "symlinks: exit $rc, link.json $(stat -c %F link.json), dangling.json $(stat -c %F dangling.json)"; fi

timeout 60 "$exe" "${run[@]}" -summary real >log 2>&1; rc=$?
if [ $rc -eq 1 ] && [ -d real ] && grep -q "is a directory" log; then echo "ok   a directory is refused: $(grep error: log)"
else bad "directory: exit $rc"; fi
exit $fail
