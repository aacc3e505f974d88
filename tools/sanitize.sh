#!/usr/bin/env bash
# Builds dsr with AddressSanitizer and UndefinedBehaviorSanitizer (-DDSR_SANITIZE=address,undefined,
# GCC) in build-sanitize/ and runs the whole test suite there; any sanitizer report fails its test.
# Planes are poisoned (DSR_POISON_PLANES): an element read before it is written changes an image.
#   tools/sanitize.sh [ctest arguments, e.g. -R Shading]
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build-sanitize -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDSR_SANITIZE=address,undefined \
  -DDSR_POISON_PLANES=ON -DDSR_BUILD_BENCH=OFF > /dev/null
cmake --build build-sanitize
# Leaks are reported too; TBB's and Embree's worker threads keep their arenas until exit, which LSan
# does not count as a leak.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tools/lsan.supp}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
# AddressSanitizer intercepts dlopen, which then searches the library path of its own runtime, not
# the RUNPATH of the program: name the image module (OpenImageIO's) by its path.
export DSR_IMAGE_IO_MODULE=${DSR_IMAGE_IO_MODULE:-$PWD/build-sanitize/lib/libdsr_image_io.so}
ctest --test-dir build-sanitize -j2 --output-on-failure "$@"
