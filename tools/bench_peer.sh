#!/usr/bin/env bash
# Side by side with OpenSplat's CPU trainer (../shared/reference/peers.md §1.5): the re-created
# peer scene (odgs synth --scene spheres: 40 pinhole cameras 640x480 on a ring, 20k points),
# trained 2000 iterations at 160x120 (--downscale 4) with OpenSplat's `-n 2000` schedule
# semantics (densification from iteration 500 every 100 until n/2 = 1000, position learning
# rate decayed over the n iterations, SH degree raised every 1000, no opacity reset), one camera
# held out and the other 39 trained, as `opensplat DIR --cpu -n 2000 --val --val-image NAME`.
# Prints and writes OUT/results.md: held-out loss (0.8 L1 + 0.2 D-SSIM, OpenSplat's validation
# loss), PSNR, SSIM, Gaussians and seconds per held-out camera, read from each metrics.json.
#
#   tools/bench_peer.sh [--build DIR] [--out DIR] [--views "16 8"] [--iterations 2000]
set -euo pipefail
cd "$(dirname "$0")/.."
build=build out=bench_peer_out views="16 8" iterations=2000
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) build=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --views) views=$2; shift 2 ;;
    --iterations) iterations=$2; shift 2 ;;
    *) echo "bench_peer.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
odgs="$build/odgs"
[[ -x "$odgs" ]] || { echo "bench_peer.sh: $odgs not found (build the odgs target first)" >&2; exit 2; }
mkdir -p "$out"
scene="$out/spheres"
[[ -f "$scene/transforms.json" ]] || "$odgs" synth --scene spheres --out "$scene" --quiet
# OpenSplat's -n N: split/duplicate until N/2, means learning rate decayed over N steps. The
# other schedule numbers of config/default.yaml already equal OpenSplat's defaults.
cfg="$out/opensplat_schedule.yaml"
sed -e "s/^    stop_iteration: 15000 /    stop_iteration: $((iterations / 2)) /" \
    -e "s/mean_max_steps: 30000/mean_max_steps: $iterations/" config/default.yaml > "$cfg"
grep -q "stop_iteration: $((iterations / 2)) " "$cfg" && grep -q "mean_max_steps: $iterations" "$cfg" ||
  { echo "bench_peer.sh: could not set the schedule in $cfg (config/default.yaml changed?)" >&2; exit 1; }
source tools/bench_lib.sh
table="$out/results.md"
{
  echo "| held-out camera | iterations | train views | Gaussians | held-out loss | PSNR | SSIM | seconds |"
  echo "|---|---|---|---|---|---|---|---|"
} > "$table.tmp"
for v in $views; do
  # The held-out camera first, then --hold-out-every N (N = frame count) holds out only it.
  d="$out/spheres_val$v"
  rm -rf "$d" && mkdir -p "$d"
  ln -s "$(cd "$scene" && pwd)/images" "$d/images"
  ln -s "$(cd "$scene" && pwd)/points.ply" "$d/points.ply"
  n=$(grep -c '"file_path": "images/' "$scene/transforms.json")
  awk -v v="$v" '/"file_path": "images\// {f[k++]=$0; next} k==0 {print; next} {tail[t++]=$0}
       END {for (i = 0; i < k; i++) { line = f[(i + v) % k]; sub(/,$/, "", line); print line (i + 1 < k ? "," : "") }
            for (i = 0; i < t; i++) print tail[i]}' "$scene/transforms.json" > "$d/transforms.json"
  run="$out/val$v"
  "$odgs" train --log "$d" --out "$run" --iterations "$iterations" --schedule-iterations 30000 --downscale 4 \
    --hold-out-every "$n" --config "$cfg" --no-images --quiet > "$run.log" 2>&1 ||
    { echo "bench_peer.sh: run failed, see $run.log" >&2; exit 1; }
  m="$run/metrics.json"
  printf '| %04d | %s | %s | %s | %.4f | %.2f | %.4f | %.1f |\n' "$v" "$(json "$m" iterations)" "$(json "$m" num_train_views)" \
    "$(json "$m" num_gaussians)" "$(json "$m" loss)" "$(json "$m" psnr)" "$(json "$m" ssim)" "$(json "$m" train_seconds)" >> "$table.tmp"
done
mv "$table.tmp" "$table"
echo "bench_peer.sh: table written to $table (machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2))"
cat "$table"
