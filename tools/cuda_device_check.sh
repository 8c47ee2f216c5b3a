#!/usr/bin/env bash
# Issue 15's GPU check in one prepared run (GPU time is short: minutes).
#   tools/cuda_device_check.sh pack [DIR=.cuda_check]
#       here (Debian 12, CUDA toolkit, no GPU needed): builds build/ with the CUDA backend and
#       packs the CUDA tests (test_cuda_check) and benchmark (bench_rasterizer_cuda) with the
#       shared libraries they use into DIR/cuda_check.tar.xz (about 50 MB, OpenCV's closure; the GPU machine has
#       none of Debian's packages). .cuda_check/ is git-ignored: carry it.
#   tools/cuda_device_check.sh run [DIR=.cuda_check] [OUT=$OUT]
#       on the GPU machine: nvidia-smi, the CUDA-against-CPU tests, the benchmark
#       (3 repetitions, medians) into OUT: gpu.txt, tests.txt, bench.txt, bench.json, rc.txt.
#       About 3 minutes on an H100 (estimate: not yet run on one).
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-}
dir=${2:-.cuda_check}
case "$mode" in
  pack)
    [ -f build/CMakeCache.txt ] || cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DODGS_CUDA=ON
    grep -q "^ODGS_CUDA:STRING=OFF" build/CMakeCache.txt && { echo "cuda_device_check: build/ has ODGS_CUDA=OFF" >&2; exit 2; }
    cmake --build build --target test_cuda_check bench_rasterizer_cuda -j "$(nproc)"
    rm -rf "$dir" && mkdir -p "$dir/stage/lib"
    cp build/tests/test_cuda_check build/bench/bench_rasterizer_cuda "$dir/stage/"
    # Every shared library but glibc's own (the GPU machine's glibc is newer and compatible).
    for bin in "$dir/stage/test_cuda_check" "$dir/stage/bench_rasterizer_cuda"; do
      ldd "$bin" | awk '/=> \// {print $3}' | while read -r so; do
        case "$(basename "$so")" in
          libc.so*|libm.so*|libpthread.so*|libdl.so*|librt.so*|ld-linux*|libcuda.so*) ;;
          *) cp -n "$so" "$dir/stage/lib/" ;;
        esac
      done
    done
    tar -C "$dir/stage" -cf - . | xz -9 -T0 > "$dir/cuda_check.tar.xz"
    rm -rf "$dir/stage"
    du -sh "$dir/cuda_check.tar.xz"
    ;;
  run)
    out=${3:-${OUT:?set OUT or pass it}}
    stage=/tmp/odgs_cuda_check
    rm -rf "$stage" && mkdir -p "$stage"
    python3 -c 'import sys, tarfile; tarfile.open(sys.argv[1]).extractall(sys.argv[2])' "$dir/cuda_check.tar.xz" "$stage"
    export LD_LIBRARY_PATH="$stage/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
    export ODGS_REQUIRE_CUDA=1  # the device tests fail instead of skipping
    nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv | tee "$out/gpu.txt"
    # The packed binaries need glibc >= 2.36 (Debian 12's); a missing library shows here.
    { ldd --version | sed -n 1p; ldd "$stage/test_cuda_check" | grep "not found" || true; } | tee -a "$out/gpu.txt"
    set +e
    "$stage/test_cuda_check" 2>&1 | tee "$out/tests.txt"
    tests_rc=${PIPESTATUS[0]}
    "$stage/bench_rasterizer_cuda" --benchmark_repetitions=3 --benchmark_report_aggregates_only=true \
      --benchmark_out="$out/bench.json" --benchmark_out_format=json 2>&1 | tee "$out/bench.txt"
    bench_rc=${PIPESTATUS[0]}
    echo "tests rc=$tests_rc bench rc=$bench_rc" | tee "$out/rc.txt"
    [ "$tests_rc" -eq 0 ] && [ "$bench_rc" -eq 0 ]
    ;;
  *) sed -n '2,12p' "$0"; exit 2 ;;
esac
