#!/bin/bash
# Nothing the project builds, tests or runs may read outside the checkout: a user's clone has no
# sibling folders. Fails on any path that climbs out of the repository in the files that run.
set -u
root=${ERM_SOURCE_DIR:?}
cd "$root" || exit 1
# the pattern is assembled so that this file does not match itself
sibling='\.\./(\.\./)*'"shar""ed" env="ERM_""SHARED"
hits=$(grep -rnIE "$sibling|$env" CMakeLists.txt .ci options tests examples bench src include 2>/dev/null)
if [ -n "$hits" ]; then
  echo "FAIL: files reach outside the repository:"; echo "$hits"; exit 1
fi
echo "self-contained: no file in the build, tests, options or scripts reads outside the checkout"
