#!/usr/bin/env bash
# Fuzzes the parsers that read untrusted files (PLY maps and point clouds, the YAML config,
# trajectory tables, a log's views.txt / timestamps.txt, MJPEG buffers, node checkpoints, render requests) with libFuzzer + ASan + UBSan.
#   tools/fuzz.sh [--seconds S=60] [--runs N] [--jobs J=1] [TARGET...]   (default: every target)
# --runs N stops a target after N executions (S seconds stay its limit): the 10^6-per-target
# campaign is tools/fuzz.sh --runs 1000000 --seconds 3600.
# Builds build-fuzz/ with clang (-DODGS_FUZZ=ON), copies each seed corpus
# (tests/fuzz/corpus/<target>) to build-fuzz/corpus/<target> so what the fuzzer adds stays
# out of the repository, runs each target for S seconds and prints a JSON summary
# (build-fuzz/fuzz_report.json). A finding leaves crash-*/leak-*/timeout-* files in
# build-fuzz/findings/<target>/ and makes the script exit 1; reproduce one with
# build-fuzz/tests/fuzz_<target> FILE. Needs clang + libFuzzer: tools/setup.sh --with-fuzz.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=60
runs=-1
jobs=1
targets=()
while (($#)); do
  case "$1" in
    --seconds) seconds=$2; shift 2 ;;
    --runs) runs=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    -h|--help) sed -n '2,12p' "$0"; exit 0 ;;
    -*) echo "fuzz.sh: unknown option $1" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
all=(gaussian_ply point_cloud config trajectory jpeg checkpoint euroc_csv render_request transforms log_tables)
((${#targets[@]})) || targets=("${all[@]}")
tools/setup.sh --with-fuzz --no-build
command -v clang++ > /dev/null || { echo "fuzz.sh: clang++ not found" >&2; exit 2; }
if [ ! -f build-fuzz/CMakeCache.txt ]; then
  cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_C_COMPILER=clang \
    -DCMAKE_CXX_COMPILER=clang++ -DODGS_FUZZ=ON -DODGS_BUILD_BENCH=OFF
fi
cmake --build build-fuzz -j "$(nproc)" --target $(printf 'fuzz_%s ' "${targets[@]}")
# The targets write each input to a scratch file under $TMPDIR: tmpfs when there is one
# (about 25 % more executions per second than a disk-backed /tmp on the 2-core VM).
if [ -z "${TMPDIR:-}" ] && [ -d /dev/shm ] && [ -w /dev/shm ]; then export TMPDIR=/dev/shm; fi
status=0
rows=()  # "target executions corpus_files findings exit_code", one per target, for the JSON report
for t in "${targets[@]}"; do
  corpus=build-fuzz/corpus/$t
  findings=build-fuzz/findings/$t
  mkdir -p "$corpus" "$findings"
  cp -n tests/fuzz/corpus/"$t"/* "$corpus"/ 2> /dev/null || true
  log=build-fuzz/findings/$t.log
  echo "fuzz.sh: $t for ${seconds}s$( ((runs > 0)) && echo " or $runs executions")"
  start=$(date +%s)
  set +e
  # From build-fuzz/: with --jobs, libFuzzer writes its fuzz-N.log files into the working directory.
  (cd build-fuzz && ASAN_OPTIONS=detect_leaks=1:allocator_may_return_null=1 \
    UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1 \
    tests/fuzz_"$t" corpus/"$t" -max_total_time="$seconds" -runs="$runs" -jobs="$jobs" -workers="$jobs" \
    -rss_limit_mb=2048 -max_len=65536 -timeout=10 -artifact_prefix=findings/"$t"/ -print_final_stats=1) > "$log" 2>&1
  rc=$?
  set -e
  executed=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  found=$(find "$findings" -maxdepth 1 -type f | wc -l)
  if ((rc != 0 || found > 0)); then
    status=1
    echo "fuzz.sh: $t: FINDING (exit $rc, $found files in $findings); log $log" >&2
    grep -m3 -E "ERROR|fuzz $t|runtime error" "$log" >&2 || true
  fi
  rows+=("$t ${executed:-0} $(find "$corpus" -type f | wc -l) $found $rc $(($(date +%s) - start))")
done
# The report through a JSON library (python3's json), not by hand.
python3 - "$seconds" "$runs" "${rows[@]}" > build-fuzz/fuzz_report.json <<'PY'
import json, sys
seconds, rows = float(sys.argv[1]), [r.split() for r in sys.argv[3:]]
targets = {t: {"executions": int(e), "seconds": int(w), "corpus_files": int(c), "findings": int(f), "exit_code": int(x)}
           for t, e, c, f, x, w in rows}
print(json.dumps({"seconds_per_target": seconds, "max_runs_per_target": int(sys.argv[2]), "targets": targets}, indent=2))
PY
cat build-fuzz/fuzz_report.json
exit $status
