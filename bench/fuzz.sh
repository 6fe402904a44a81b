#!/usr/bin/env bash
# Long fuzz campaign over the mesh readers (.fe, .off, .h5). With clang and libFuzzer (Debian:
# clang, libclang-rt-14-dev) the library is rebuilt under ASan + UBSan in build-fuzz/ and each
# reader gets a coverage-guided run of SECONDS; without clang the deterministic mutator of the
# suite runs with MUTANTS per seed file. Findings (crashes, hangs, unclean refusals) are kept in
# build-fuzz/findings/. usage: bench/fuzz.sh [SECONDS per reader] [MUTANTS]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600} mutants=${2:-20000}
out=build-fuzz
mkdir -p "$out/findings"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
if command -v clang >/dev/null && ls /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a >/dev/null 2>&1; then
  san="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -g -O1"
  CC=clang cmake -S . -B "$out" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DERM_LIBFUZZER=ON \
    -DCMAKE_C_FLAGS="$san" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" >/dev/null
  cmake --build "$out" -j "$(nproc)" --target fuzz_fe fuzz_off fuzz_h5 >/dev/null
  export ASAN_OPTIONS=halt_on_error=1:detect_leaks=0 UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
  for fmt in fe off h5; do
    corpus=$out/corpus_$fmt
    mkdir -p "$corpus"
    cp -n tests/fuzz/corpus/$fmt/* "$corpus/"
    echo "fuzz.sh: $fmt reader, libFuzzer for $seconds s (corpus $corpus)"
    (cd "$out" && nice ./tests/fuzz/fuzz_$fmt -max_total_time="$seconds" -timeout=30 -rss_limit_mb=4096 \
      -seed=1 -artifact_prefix=findings/$fmt- -close_fd_mask=1 "corpus_$fmt" 2>&1 | grep -E "^#[0-9]+.*(DONE|pulse)|ERROR|finding|SUMMARY" | tail -5) || true
  done
else
  echo "fuzz.sh: clang/libFuzzer not found; deterministic mutator, $mutants mutants per seed file"
  cmake -S . -B "$out" -DCMAKE_BUILD_TYPE=Release >/dev/null
  cmake --build "$out" -j "$(nproc)" --target fuzz_campaign >/dev/null
  nice "$out/tests/fuzz/fuzz_campaign" -fuzz_corpus tests/fuzz/corpus -fuzz_work "$out/findings" \
    -fuzz_mutants "$mutants" -fuzz_seed "$RANDOM"
fi
ls "$out/findings" | grep -v '^mutant\.' || echo "fuzz.sh: no findings"
