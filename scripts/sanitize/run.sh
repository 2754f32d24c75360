#!/usr/bin/env bash
# `make test-sanitize`: the core, the plugin and their tests built with AddressSanitizer and
# UndefinedBehaviorSanitizer (build/sanitize), then
#   1. the core's unit tests (ctest),
#   2. a subset of the pymeshlab tests (below) in a Python with the sanitizer runtimes preloaded
#      and the sanitized plugin loaded (SDSTYLIZE_PLUGIN).
# Any report fails the run. The only suppressions are for pymeshlab and Qt
# (scripts/sanitize/suppressions.txt, each explained there). Needs `make setup` first.
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
export SDSTYLIZE_CACHE=${SDSTYLIZE_CACHE:-${XDG_CACHE_HOME:-$HOME/.cache}/sdstylize}
PY=$root/.venv/bin/python
build=build/sanitize

meshlab=$(bash scripts/setup/meshlab_source.sh)
pymeshlab_lib=$("$PY" -c 'import os, pymeshlab; print(os.path.join(os.path.dirname(pymeshlab.__file__), "lib"))')
launcher=()
if command -v ccache >/dev/null; then
  export CCACHE_DIR=${CCACHE_DIR:-$SDSTYLIZE_CACHE/ccache}
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
if [[ ! -f $build/build.ninja ]]; then
  cmake -S plugin -B $build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DSDSTYLIZE_SANITIZE=ON \
    "${launcher[@]}" -DMESHLAB_SOURCE_DIR="$meshlab" -DPYMESHLAB_LIB_DIR="$pymeshlab_lib" >/dev/null
fi
ninja -C $build >/dev/null || ninja -C $build

supp=$root/scripts/sanitize/suppressions.txt
# Leaks are checked in the unit tests; in Python, the interpreter and pymeshlab keep their
# allocations until exit by design, so a leak report there would say nothing about the plugin.
common=abort_on_error=1:halt_on_error=1:print_stacktrace=1
export UBSAN_OPTIONS=$common:suppressions=$supp
export ASAN_OPTIONS=$common:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1
start=$SECONDS
ctest --test-dir $build --output-on-failure -j2
echo "test-sanitize: unit tests in $((SECONDS - start)) s" >&2

# pymeshlab is not instrumented: the runtimes go first into the process (LD_PRELOAD). ODR and
# container-overflow checks need every module instrumented, so they are off there.
asan=$(gcc -print-file-name=libasan.so)
ubsan=$(gcc -print-file-name=libubsan.so)
export ASAN_OPTIONS=$common:detect_leaks=0:detect_odr_violation=0:detect_container_overflow=0:suppressions=$supp
export SDSTYLIZE_PLUGIN=$root/$build/plugins/libfilter_sd_stylization.so
export SDSTYLIZE_EMBED=$root/$build/tools/sdstylize_embed
# Every filter path (skeleton file, automatic, hints, inspection layers, re-solves, quality),
# every refusal, the automatic embedding on the sample characters, and the fuzz corpus' slice.
start=$SECONDS
LD_PRELOAD="$asan $ubsan" SDSTYLIZE_FUZZ_TIME_LIMIT=300 "$PY" -m pytest -q -p no:cacheprovider \
  tests/test_sd_filter.py tests/test_sd_filter_errors.py tests/test_sd_embedding.py \
  tests/test_fuzz.py "$@"
echo "test-sanitize: pymeshlab tests in $((SECONDS - start)) s" >&2
