#!/usr/bin/env bash
# ATE vs tracking speed of `odgs track` for a few settings (features per frame, local BA
# window, detector), so speed can be traded against error knowingly.
#
#   tools/bench_track.sh [BUILD_DIR] [LOG_DIR...]
#
# Defaults: build-slam, the three benchmark logs under /work/shared/data when present.
# Prints one row per (log, setting) and writes OUT/bench_track.json (OUT = $BENCH_OUT or
# /tmp/odgs_bench_track). Each setting runs once; numbers on a shared 2-core VM vary
# (compare CPU ms, which the other processes do not inflate much).
set -euo pipefail
BUILD=${1:-build-slam}
shift || true
LOGS=("$@")
if [ ${#LOGS[@]} -eq 0 ]; then
  for d in oa-roam-A oa-ego-A oa-roam-A-1k; do
    [ -d "/work/shared/data/$d" ] && LOGS+=("/work/shared/data/$d")
  done
fi
[ ${#LOGS[@]} -gt 0 ] || { echo "bench_track: no logs given and no benchmark data found" >&2; exit 2; }
ODGS="$BUILD/odgs"
[ -x "$ODGS" ] || { echo "bench_track: $ODGS not built (ninja -C $BUILD odgs)" >&2; exit 2; }
OUT=${BENCH_OUT:-/tmp/odgs_bench_track}
mkdir -p "$OUT"
SETTINGS=(
  "--features 800"
  "--features 1500"
  "--features 2500"
  "--features 1500 --ba-window 3"
  "--features 1500 --ba-window 10"
  "--features 1500 --no-ba"
  "--features 1500 --detector cube"
)
rows=()
for log in "${LOGS[@]}"; do
  name=$(basename "$log")
  for s in "${SETTINGS[@]}"; do
    tag=$(echo "$name $s" | tr -c 'A-Za-z0-9\n' '_')
    "$ODGS" track --log "$log" --out "$OUT/$tag" --quiet $s > "$OUT/$tag.log" 2>&1 || { echo "FAILED: $name $s (see $OUT/$tag.log)"; continue; }
    if "$ODGS" eval ate --est "$OUT/$tag/trajectory.tum" --gt "$log/gt.txt" --json "$OUT/$tag/ate.json" > /dev/null 2>&1; then :; else
      echo '{"ate_rmse_m": -1, "ate_rmse_percent_of_path": -1}' > "$OUT/$tag/ate.json"
    fi
    rows+=("$name|$s|$OUT/$tag")
  done
done
python3 - "$OUT/bench_track.json" "${rows[@]}" <<'PY'
import json, sys
out, rows = sys.argv[1], sys.argv[2:]
table = []
print(f"{'log':14} {'setting':34} {'ATE m':>8} {'ATE %':>7} {'tracked':>8} {'feat':>5} {'inl':>4} {'ext ms':>6} {'trk ms':>7} {'cpu ms':>7} {'FPS':>6} {'map ms':>7} {'FPS+map':>7} {'KFs':>4}")
print("  feat/inl: median features and pose inliers per frame; ext/trk ms: median wall ms of extraction / extraction+tracking;")
print("  cpu ms: median thread CPU ms of extraction+tracking; FPS = 1000 / trk ms; map ms: median mapping ms per frame (inline)")
for r in rows:
    name, setting, d = r.split('|')
    t = json.load(open(d + '/track.json')); a = json.load(open(d + '/ate.json'))
    med = lambda k: sorted(f[k] for f in t['per_frame'])[len(t['per_frame']) // 2]
    feats, inl, ext = med('features'), med('tracked'), med('extract_ms')
    row = dict(log=name, setting=setting, ate_rmse_m=a['ate_rmse_m'], ate_percent=a['ate_rmse_percent_of_path'],
               tracked_after_init=t['tracked_fraction_after_init'], features_median=feats, inliers_median=inl,
               extract_ms_median=ext,
               tracking_ms_median=t['tracking_ms_median'], tracking_cpu_ms_median=t['tracking_cpu_ms_median'],
               tracking_fps_median=t['tracking_fps_median'], mapping_ms_median=t['mapping_ms_median'],
               fps_including_mapping=t['fps_including_mapping'], keyframes=t['keyframes'])
    table.append(row)
    print(f"{name:14} {setting:34} {row['ate_rmse_m']:8.4f} {row['ate_percent']:7.3f} {100*row['tracked_after_init']:7.1f}% "
          f"{feats:5d} {inl:4d} {ext:6.1f} {row['tracking_ms_median']:7.1f} {row['tracking_cpu_ms_median']:7.1f} {row['tracking_fps_median']:6.1f} "
          f"{row['mapping_ms_median']:7.1f} {row['fps_including_mapping']:7.1f} {row['keyframes']:4d}")
json.dump(table, open(out, 'w'), indent=1)
print("wrote", out)
PY
