#!/usr/bin/env bash
# docs/options.md must be what examples/options_doc.sh makes from the current `ermorph -help`.
set -euo pipefail
ermorph=$1
cd "$ERM_SOURCE_DIR"
diff -u docs/options.md <(bash examples/options_doc.sh "$ermorph") && echo "docs/options.md matches -help"
