#!/usr/bin/env bash
# Ctrl-C during `odgs map`: the node's own stop path, not an unhandled signal (which also
# exits 130): it says so, writes map.ply, report.json (interrupted) and a checkpoint holding
# the views it mapped, and `--resume` continues from that checkpoint to a finished map.
set -uo pipefail
odgs=$1
source "$(dirname "$0")/script_lib.sh"

tiny_log "$tmp/log"
# Refinement that would not end by itself: the stop can only come from the signal.
"$odgs" map --log "$tmp/log" --out "$tmp/m" --poses gt --refine-iterations 100000000 > "$tmp/out.txt" 2> "$tmp/err.txt" &
bg_pid=$!
# Progress lines every 2 s; stop once frames have been mapped.
for _ in $(seq 600); do
  grep -q "mapped [1-9]" "$tmp/err.txt" && break
  kill -0 "$bg_pid" 2> /dev/null || break
  sleep 0.1
done
grep -q "mapped [1-9]" "$tmp/err.txt" || bad "odgs map mapped no frame: $(tail -3 "$tmp/err.txt")"
kill -INT "$bg_pid"
wait "$bg_pid"
rc=$?
bg_pid=""
[ "$rc" -eq 130 ] || bad "odgs map exited $rc after Ctrl-C (want 130): $(tail -3 "$tmp/err.txt")"
grep -q "interrupted; outputs written to" "$tmp/err.txt" || bad "no 'interrupted; outputs written' line: the signal was not handled"
[ -s "$tmp/m/map.ply" ] || bad "no map.ply after Ctrl-C"
[ -s "$tmp/m/checkpoint.odgs" ] || bad "no checkpoint.odgs after Ctrl-C"
grep -q '"interrupted": true' "$tmp/m/report.json" || bad "report.json does not say interrupted"

# Resume: the checkpoint's Gaussians and views come back, and the run finishes.
"$odgs" map --log "$tmp/log" --out "$tmp/m" --poses gt --resume "$tmp/m" --refine-iterations 20 > "$tmp/out2.txt" \
  2> "$tmp/err2.txt"
rc=$?
[ "$rc" -eq 0 ] || bad "odgs map --resume exited $rc: $(tail -3 "$tmp/err2.txt")"
line=$(grep "resuming:" "$tmp/err2.txt")
gaussians=$(echo "$line" | sed -n 's/.*resuming: \([0-9]*\) Gaussians, \([0-9]*\) views.*/\1/p')
views=$(echo "$line" | sed -n 's/.*resuming: \([0-9]*\) Gaussians, \([0-9]*\) views.*/\2/p')
[ -n "$gaussians" ] && [ "$gaussians" -gt 0 ] || bad "the resumed run did not start from the checkpoint's Gaussians: '$line'"
[ -n "$views" ] && [ "$views" -gt 0 ] || bad "the resumed run did not start from the checkpoint's views: '$line'"
grep -q '"interrupted": false' "$tmp/m/report.json" || bad "the resumed run's report.json says interrupted"

[ "$fail" -eq 0 ] && echo "map sigint test passed (checkpoint of $views views, $gaussians Gaussians resumed)"
exit "$fail"
