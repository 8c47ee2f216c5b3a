#!/usr/bin/env bash
# End-to-end smoke test of the CLI: odgs synth (tiny log) -> odgs map (the node, ground-truth
# poses: a 64-px log is too small for the front end) -> map.ply + report.json; odgs train ->
# metrics.json reproduced by --eval-only; odgs render of the map; bad flags rejected clearly.
set -euo pipefail
odgs=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$odgs" synth --out "$tmp/log" --width 64 --frames 9 --persp-every 4 --persp-size 16 --quiet
"$odgs" map --log "$tmp/log" --out "$tmp/map" --poses gt --refine-iterations 30 --quiet
test -s "$tmp/map/map.ply"
test -s "$tmp/map/trajectory.tum"
test -s "$tmp/map/checkpoint.odgs"
grep -q '"held_out"' "$tmp/map/report.json"
grep -q '"gaussians"' "$tmp/map/report.json"
"$odgs" train --log "$tmp/log" --out "$tmp/train" --iterations 40 --quiet
grep -q '"num_gaussians"' "$tmp/train/metrics.json"
# Evaluating the saved map without training reproduces the metrics of the run that made it.
"$odgs" train --log "$tmp/log" --init "$tmp/train/map.ply" --eval-only --out "$tmp/eval" --quiet --no-images
psnr_of() { python3 -c 'import json, sys; v = json.load(open(sys.argv[1]))["psnr"]; assert isinstance(v, float), v; print(repr(v))' "$1"; }
test -n "$(psnr_of "$tmp/train/metrics.json")"
test "$(psnr_of "$tmp/train/metrics.json")" = "$(psnr_of "$tmp/eval/metrics.json")"
"$odgs" render --map "$tmp/map/map.ply" --pose 0 0 1 0 0 0 1 --erp 64 --out "$tmp/view.png"
test -s "$tmp/view.png"
if "$odgs" map --log "$tmp/log" --out "$tmp/map2" --poses bogus 2> "$tmp/err.txt"; then
  echo "odgs map accepted --poses bogus" >&2; exit 1
fi
grep -q "poses must be track or gt" "$tmp/err.txt"
if "$odgs" map --log "$tmp/log" --out "$tmp/map3" --resume "$tmp/nowhere" 2> "$tmp/err2.txt"; then
  echo "odgs map accepted a missing checkpoint" >&2; exit 1
fi
grep -q "no checkpoint here" "$tmp/err2.txt"
echo "map smoke test passed"
