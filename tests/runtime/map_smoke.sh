#!/usr/bin/env bash
# End-to-end smoke test of the main job: odgs synth (tiny log) -> odgs map -> map.ply + metrics.json,
# then odgs render of the map, and a bad --poses value rejected with a clear error.
set -euo pipefail
odgs=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$odgs" synth --out "$tmp/log" --width 64 --frames 9 --persp-every 4 --persp-size 16 --quiet
"$odgs" map --log "$tmp/log" --out "$tmp/map" --budget-seconds 3 --quiet
test -s "$tmp/map/map.ply"
grep -q '"psnr"' "$tmp/map/metrics.json"
grep -q '"num_gaussians"' "$tmp/map/metrics.json"
# Evaluating the saved map without training reproduces the metrics of the run that made it.
"$odgs" train --log "$tmp/log" --init "$tmp/map/map.ply" --eval-only --out "$tmp/eval" --quiet --no-images
psnr_of() { sed -n 's/^  "psnr": \([^,]*\),$/\1/p' "$1"; }
test -n "$(psnr_of "$tmp/map/metrics.json")"
test "$(psnr_of "$tmp/map/metrics.json")" = "$(psnr_of "$tmp/eval/metrics.json")"
"$odgs" render --map "$tmp/map/map.ply" --pose 0 0 1 0 0 0 1 --erp 64 --out "$tmp/view.png"
test -s "$tmp/view.png"
if "$odgs" map --log "$tmp/log" --out "$tmp/map2" --poses bogus 2> "$tmp/err.txt"; then
  echo "odgs map accepted --poses bogus" >&2; exit 1
fi
grep -q "poses must be gt or track" "$tmp/err.txt"
echo "map smoke test passed"
