#!/usr/bin/env bash
# Builds dsr's libFuzzer targets (clang, -fsanitize=fuzzer,address,undefined) and runs them.
#
#   tools/fuzz.sh [--target gltf|exr|all] [--minutes N]   a campaign of N minutes per target (default 15)
#   tools/fuzz.sh --regression                            replays fuzz/regression/<target>/* once (fails on a crash)
#
# Seeds are made at run time, never committed: every scene under scenes/ (and of $DSR_SCENES, when
# set) packed into one .glb (fuzz/pack_glb.cpp), and small EXRs that dsr renders itself.
# Work (corpus, crashes as crash-*, oom-*, timeout-*, logs) goes to build-fuzz/work/<target>/.
# A finding, once fixed, is copied into fuzz/regression/<target>/ (small files only).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
target=all minutes=15 regression=0
while [ $# -gt 0 ]; do
  case "$1" in
  --target) target=$2; shift 2 ;;
  --minutes) minutes=$2; shift 2 ;;
  --regression) regression=1; shift ;;
  *) echo "usage: tools/fuzz.sh [--target gltf|exr|all] [--minutes N] [--regression]" >&2; exit 2 ;;
  esac
done
extra_scenes=${DSR_SCENES:-}
build=$root/build-fuzz

if ! command -v clang++ > /dev/null || ! ls /usr/lib/llvm-*/lib/clang/*/lib/linux/libclang_rt.fuzzer-x86_64.a > /dev/null 2>&1; then
  echo "fuzz: installing clang and its fuzzer runtime"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends clang libclang-rt-14-dev
fi
cmake -S . -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DDSR_SANITIZE=address,undefined -DDSR_FUZZ=ON -DDSR_BUILD_TESTS=OFF -DDSR_BUILD_BENCH=OFF > /dev/null
cmake --build "$build" --target fuzz_gltf fuzz_exr pack_glb dsr_cli

export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/tools/lsan.supp}
targets=(gltf exr)
[ "$target" = all ] || targets=("$target")

if [ "$regression" = 1 ]; then
  for t in "${targets[@]}"; do
    files=("$root"/fuzz/regression/"$t"/*)
    [ -e "${files[0]}" ] || continue
    echo "fuzz: replaying ${#files[@]} regression inputs for $t"
    "$build/fuzz/fuzz_$t" -rss_limit_mb=2048 "${files[@]}" 2>&1 | tail -n 3
  done
  exit 0
fi

make_seeds() {
  local t=$1 seed=$2
  rm -rf "$seed" && mkdir -p "$seed"
  if [ "$t" = gltf ]; then
    for f in "$root"/scenes/*/*.gltf "$root"/scenes/*/*/*.gltf ${extra_scenes:+"$extra_scenes"/*/*.gltf}; do
      [ -e "$f" ] || continue
      local out="$seed/$(basename "${f%.gltf}").glb"
      "$build/fuzz/pack_glb" "$f" "$out" || continue
      # Large scenes make slow inputs; the small ones cover the same loader paths.
      [ "$(stat -c %s "$out")" -le 1048576 ] || rm -f "$out"
    done
  else
    local scene=$root/scenes/default/room.gltf
    "$build/dsr" render "$scene" --width 8 --height 6 -o "$seed/all.exr" --aov all > /dev/null 2>&1
    "$build/dsr" render "$scene" --width 8 --height 6 -o "$seed/half.exr" --half > /dev/null 2>&1
    "$build/dsr" render "$scene" --width 5 --height 3 -o "$seed/ids.exr" --aov Z,id,lights > /dev/null 2>&1
  fi
  # The inputs it once failed on seed it too (deep nesting among them).
  for f in "$root"/fuzz/regression/"$t"/*; do [ -e "$f" ] && cp "$f" "$seed/"; done
  echo "fuzz: $(ls "$seed" | wc -l) seeds for $t"
}

for t in "${targets[@]}"; do
  work=$build/work/$t
  mkdir -p "$work/corpus" "$work/artifacts" "$root/fuzz/regression/$t"
  make_seeds "$t" "$work/seed"
  echo "fuzz: $t for $minutes min (log: $work/log.txt)"
  set +e
  "$build/fuzz/fuzz_$t" -max_total_time=$((minutes * 60)) -rss_limit_mb=2048 -timeout=30 -max_len=1048576 \
    -print_final_stats=1 -artifact_prefix="$work/artifacts/" "$work/corpus" "$work/seed" "$root/fuzz/regression/$t" \
    > "$work/log.txt" 2>&1
  status=$?
  set -e
  grep -E "^#[0-9]+ +(INITED|DONE)|stat::|Done [0-9]+ runs" "$work/log.txt" | tail -n 12 || true
  echo "fuzz: $t exit status $status; artifacts: $(ls "$work/artifacts" | wc -l)"
done
