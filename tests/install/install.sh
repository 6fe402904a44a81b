#!/bin/bash
# cmake --install to a fresh prefix, then use the installed tree as a user would:
#  - bin/ermorph -version prints the project version;
#  - a program builds with `pkg-config --cflags --libs ermorph` and runs (tests/install/consumer.c);
#  - the same program builds through find_package(ermorph) in a CMake project.
# usage: install.sh BUILD_DIR SOURCE_DIR
set -u
build=${1:?usage: install.sh BUILD_DIR SOURCE_DIR} src=${2:?usage: install.sh BUILD_DIR SOURCE_DIR}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT; cd "$work" || exit 1
fail=0
cmake --install "$build" --prefix "$work/prefix" >install.log 2>&1 || { echo "FAIL cmake --install"; cat install.log; exit 1; }
for f in bin/ermorph include/ermorph.h lib*/libermorph.a lib*/pkgconfig/ermorph.pc lib*/cmake/ermorph/ermorphConfig.cmake; do
  compgen -G "prefix/$f" >/dev/null && echo "ok   installed $f" || { echo "FAIL not installed: $f"; fail=1; }
done
want=$(sed -nE 's/^project\(ermorph VERSION ([0-9.]+).*/\1/p' "$src/CMakeLists.txt")
got=$(prefix/bin/ermorph -version 2>&1)
[[ $got == "ermorph $want (PETSc "* ]] && echo "ok   $got" || { echo "FAIL installed ermorph -version: '$got', want 'ermorph $want (PETSc ...'"; fail=1; }

pcdir=$(dirname prefix/lib*/pkgconfig/ermorph.pc)
export PKG_CONFIG_PATH=$work/$pcdir${PKG_CONFIG_PATH:+:$PKG_CONFIG_PATH}
[ "$(pkg-config --modversion ermorph)" = "$want" ] && echo "ok   pkg-config --modversion ermorph: $want" || { echo "FAIL pkg-config --modversion"; fail=1; }
# shellcheck disable=SC2046
if cc -o consumer "$src/tests/install/consumer.c" $(pkg-config --cflags --libs ermorph) >cc.log 2>&1 && ./consumer >run.log 2>&1; then
  echo "ok   pkg-config build: $(cat run.log)"
else echo "FAIL pkg-config build or run"; cat cc.log run.log 2>/dev/null | head -20; fail=1; fi

mkdir -p cm && cat >cm/CMakeLists.txt <<CM
cmake_minimum_required(VERSION 3.18)
project(consumer C)
find_package(ermorph $want REQUIRED)
add_executable(consumer $src/tests/install/consumer.c)
target_link_libraries(consumer PRIVATE ermorph::ermorph)
CM
if cmake -S cm -B cm/build -DCMAKE_PREFIX_PATH="$work/prefix" >cm.log 2>&1 && cmake --build cm/build >>cm.log 2>&1 && cm/build/consumer >run.log 2>&1; then
  echo "ok   find_package(ermorph) build: $(cat run.log)"
else echo "FAIL find_package build or run"; tail -20 cm.log; cat run.log 2>/dev/null; fail=1; fi
exit $fail
