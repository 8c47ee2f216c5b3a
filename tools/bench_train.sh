#!/usr/bin/env bash
# Trainer benchmark: ODGS (ERP) vs the cubemap baseline (3DGS on 6 cube faces) at equal
# wall-clock budgets on the real-textured sequences, with the sequences' points3d.ply.
# Writes OUT/<seq>_<mode>_<budget>s/ (odgs train outputs) and OUT/results.md (a table for
# README's results section, numbers read from each run's metrics.json).
#
#   tools/bench_train.sh [--build DIR] [--out DIR] [--data DIR] [--budgets "120 300 600"]
#                        [--sequences "oa-ego-A oa-roam-A"] [--modes "erp cubemap"]
#                        [--max-gaussians "0 20000 50000"] [--config YAML]
# Defaults: build/, bench_train_out/, ../shared/data, budgets 120 300 600 s (2, 5, 10 min),
# no Gaussian cap (0). A list of caps gives one row per cap: PSNR against Gaussian count.
# The full default run takes 2 x 2 x (2 + 5 + 10) min = 68 min plus evaluation.
set -euo pipefail
cd "$(dirname "$0")/.."
build=build out=bench_train_out data=../shared/data budgets="120 300 600"
sequences="oa-ego-A oa-roam-A" modes="erp cubemap" caps="0" config=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --build) build=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --data) data=$2; shift 2 ;;
    --budgets) budgets=$2; shift 2 ;;
    --sequences) sequences=$2; shift 2 ;;
    --modes) modes=$2; shift 2 ;;
    --max-gaussians) caps=$2; shift 2 ;;
    --config) config=(--config "$2"); shift 2 ;;
    *) echo "bench_train.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
odgs="$build/odgs"
[[ -x "$odgs" ]] || { echo "bench_train.sh: $odgs not found (build the odgs target first)" >&2; exit 2; }
mkdir -p "$out"
source tools/bench_lib.sh
table="$out/results.md"
{
  echo "| sequence | trainer | cap | budget (s) | iterations | s/it | Gaussians | PSNR | SSIM | WS-PSNR | persp PSNR | persp SSIM |"
  echo "|---|---|---|---|---|---|---|---|---|---|---|---|"
} > "$table.tmp"
for seq in $sequences; do
  for budget in $budgets; do
    for mode in $modes; do
      for cap in $caps; do
      run="$out/${seq}_${mode}_${budget}s"
      capopt=()
      if [[ $cap != 0 ]]; then run="${run}_cap${cap}"; capopt=(--max-gaussians "$cap"); fi
      echo "== $seq $mode ${budget}s cap $cap -> $run ($(date -u +%H:%M:%S))"
      "$odgs" train --log "$data/$seq" --init "$data/$seq/points3d.ply" --out "$run" \
        --budget-seconds "$budget" --camera-model "$mode" "${capopt[@]}" "${config[@]}" --no-images > "$run.log" 2>&1 ||
        { echo "bench_train.sh: run failed, see $run.log" >&2; exit 1; }
      m="$run/metrics.json"
      name=$([[ $mode == erp ]] && echo "ODGS (ERP)" || echo "3DGS cubemap (P6)")
      printf '| %s | %s | %s | %s | %s | %.3f | %s | %.2f | %.4f | %.2f | %.2f | %.4f |\n' "$seq" "$name" \
        "$([[ $cap == 0 ]] && echo none || echo "$cap")" "$budget" \
        "$(json "$m" iterations)" "$(json "$m" seconds_per_iteration)" "$(json "$m" num_gaussians)" \
        "$(json "$m" psnr)" "$(json "$m" ssim)" "$(json "$m" ws_psnr)" "$(json "$m" persp_psnr)" \
        "$(json "$m" persp_ssim)" >> "$table.tmp"
      tail -n 7 "$run.log"
      done
    done
  done
done
mv "$table.tmp" "$table"
echo "bench_train.sh: table written to $table (machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2))"
cat "$table"
