#!/usr/bin/env bash
# docs/options.md must be what examples/options_doc.sh makes from the current `ermorph -help`, and
# the generator must succeed (a -help run that fails drops the options it would have listed).
set -euo pipefail
ermorph=$1
cd "$ERM_SOURCE_DIR"
tmp=$(mktemp); trap 'rm -f "$tmp"' EXIT
bash examples/options_doc.sh "$ermorph" >"$tmp" || { echo "FAIL examples/options_doc.sh exited $?"; exit 1; }
diff -u docs/options.md "$tmp" && echo "docs/options.md matches -help"
