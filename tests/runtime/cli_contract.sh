#!/usr/bin/env bash
# The CLI's contract, command by command:
#  - `odgs <command> --help` exits 0 and prints the command's usage (every listed command);
#  - bad input exits exactly 1 with one line "odgs <command>[ <sub>]: error: <what>" on
#    stderr naming what is wrong, never "internal error" (exit 3) or a crash;
#  - an unknown command exits 2;
#  - `odgs map --poses track` (the front end, the default) maps a generated log: every
#    frame posed, ATE and scale in report.json.
set -uo pipefail
odgs=$1
source "$(dirname "$0")/script_lib.sh"

# --- --help of every command ----------------------------------------------------------
commands=$("$odgs" --help | sed -n 's/^  \([a-z]\+\) .*/\1/p')
[ "$(echo "$commands" | wc -w)" -ge 8 ] || bad "odgs --help lists only: $commands"
for c in $commands; do
  if ! "$odgs" "$c" --help > "$tmp/help.txt" 2>&1; then bad "odgs $c --help exited non-zero"; continue; fi
  head -1 "$tmp/help.txt" | grep -q "^odgs $c — ." || bad "odgs $c --help: first line is not 'odgs $c — <summary>'"
  grep -q -- "--[a-z]" "$tmp/help.txt" || bad "odgs $c --help names no option"
  [ "$(wc -l < "$tmp/help.txt")" -ge 3 ] || bad "odgs $c --help prints no usage"
done

# --- bad input: exit code 1 and a message naming the problem --------------------------
# expect_input_error "<message fragment>" <odgs arguments...>
expect_input_error() {
  local want=$1
  shift
  "$odgs" "$@" > "$tmp/out.txt" 2> "$tmp/err.txt"
  local rc=$?
  [ "$rc" -eq 1 ] || bad "odgs $* exited $rc (want 1): $(head -c 300 "$tmp/err.txt")"
  grep -q "^odgs $1\( [a-z]*\)\?: error: " "$tmp/err.txt" || bad "odgs $*: no 'odgs $1: error:' line: $(head -c 300 "$tmp/err.txt")"
  grep -qF -- "$want" "$tmp/err.txt" || bad "odgs $*: message lacks '$want': $(head -c 300 "$tmp/err.txt")"
  if grep -q "internal error" "$tmp/err.txt"; then bad "odgs $*: internal error"; fi
}
"$odgs" synth --out "$tmp/log" --width 64 --frames 6 --persp-every 0 --quiet || bad "synth of the tiny log failed"
printf 'ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\nnan\n' > "$tmp/nan.ply"
printf 'train:\n  typo_key: 1\n' > "$tmp/typo.yaml"
expect_input_error "unknown option --bogus" devices --bogus
expect_input_error "/nope.tum: cannot open file" eval ate --est "$tmp/nope.tum" --gt "$tmp/nope.txt"
expect_input_error "cannot open PLY file" eval depth --map "$tmp/nope.ply" --log "$tmp/log"
expect_input_error "--error-max must be finite and > 0" eval depth --map "$tmp/nope.ply" --log "$tmp/log" --error-max 0
expect_input_error "--depth-statistic: 'mean' is not a depth statistic" render --map "$tmp/nope.ply" --pose 0 0 0 0 0 0 1 --erp 64 --depth --depth-statistic mean --out "$tmp/v.png"
expect_input_error "expected a metric" eval bogus
expect_input_error "/dev/video99: no such device" record --out "$tmp/rec" --device /dev/video99 --frames 3
expect_input_error "cannot open PLY file" render --map "$tmp/nope.ply" --pose 0 0 0 0 0 0 1 --erp 64 --out "$tmp/v.png"
expect_input_error "--depth z needs --pinhole" render --map "$tmp/nope.ply" --pose 0 0 0 0 0 0 1 --erp 64 --depth z --out "$tmp/v.png"
expect_input_error "give exactly one of --pose" render --map "$tmp/nope.ply" --erp 64 --out "$tmp/v.png"
expect_input_error "cannot open PLY file" export --map "$tmp/nope.ply" --out "$tmp/small.ply"
expect_input_error "--sh-degree" export --map "$tmp/nope.ply" --out "$tmp/small.ply" --sh-degree 4
expect_input_error "--out is the input map" export --map "$tmp/nan.ply" --out "$tmp/nan.ply"
expect_input_error "cannot open PLY file" serve --map "$tmp/nope.ply" --port 0
expect_input_error "--port" serve --map "$tmp/nope.ply" --port 70000
expect_input_error "--serve takes a port" map --log "$tmp/log" --out "$tmp/m4" --serve 99999
expect_input_error "--bind needs --serve" map --log "$tmp/log" --out "$tmp/m5" --bind 0.0.0.0
expect_input_error "must be an even number" synth --out "$tmp/s" --width 63
expect_input_error "does not exist" track --log "$tmp/nope" --out "$tmp/t"
expect_input_error "data set does not exist" train --log "$tmp/nope" --out "$tmp/tr"
expect_input_error "typo_key" train --log "$tmp/log" --out "$tmp/tr2" --config "$tmp/typo.yaml"
printf 'train:\n  camera_model: cubemap\n  exposure:\n    optimise: true\n' > "$tmp/cube_expo.yaml"
expect_input_error "train.exposure.optimise needs train.camera_model erp" train --log "$tmp/log" --out "$tmp/tr3" --config "$tmp/cube_expo.yaml"
printf 'train:\n  exposure:\n    min_alpha: 0\n' > "$tmp/alpha_expo.yaml"
expect_input_error "train.exposure.min_alpha must be in (0, 1]" train --log "$tmp/log" --out "$tmp/tr4" --config "$tmp/alpha_expo.yaml"
expect_input_error "poses must be track or gt" map --log "$tmp/log" --out "$tmp/m" --poses bogus
expect_input_error "no checkpoint here" map --log "$tmp/log" --out "$tmp/m2" --resume "$tmp/nowhere"
expect_input_error "--max-frames" map --log "$tmp/log" --out "$tmp/m3" --max-frames -4
[ -e "$tmp/rec" ] && bad "odgs record created its output folder for a missing camera"
"$odgs" bogus > /dev/null 2>&1
rc=$?
[ "$rc" -eq 2 ] || bad "unknown command exited $rc (want 2)"

# --- odgs train with per-view exposure on a log filmed with a changing exposure --------
printf 'train:\n  exposure:\n    optimise: true\n' > "$tmp/expo.yaml"
if "$odgs" synth --reexpose "$tmp/log" --out "$tmp/log_x" --exposure 0.3 --exposure-period 4 > /dev/null 2>&1 &&
   "$odgs" train --log "$tmp/log_x" --out "$tmp/train_x" --iterations 40 --config "$tmp/expo.yaml" --quiet \
     > "$tmp/train_x.txt" 2>&1; then
  m="$tmp/train_x/metrics.json"
  grep -q '"optimised": true' "$m" || bad "metrics.json does not say the exposures were optimised"
  fitted=$(grep -o '"fitted_against_the_map": [0-9]*' "$m" | grep -o '[0-9]*$')
  views=$(grep -o '"num_train_views": [0-9]*' "$m" | grep -o '[0-9]*$')
  [ -n "$fitted" ] && [ "$fitted" = "$views" ] || bad "odgs train fitted '$fitted' of '$views' training views' exposures"
  grep -q "exposure        per view: gains" "$tmp/train_x/summary.txt" || bad "summary.txt has no exposure line"
  # Held-out frames (0: gains 1, 1.18, 1.30 as filmed) are scored at gains fitted against the map.
  python3 -c 'import json, sys
h = json.load(open(sys.argv[1]))["exposure"]["held_out_gains"]
assert h and all(abs(g - 1) > 0.02 for v in h.values() for g in v[1:]), h' "$m" ||
    bad "metrics.json: the held-out frames' gains were not fitted"
else
  bad "odgs train with train.exposure.optimise failed: $(tail -5 "$tmp/train_x.txt")"
fi

# --- odgs map with the front end ------------------------------------------------------
"$odgs" synth --out "$tmp/log256" --width 256 --frames 24 --persp-every 0 --points 0 --quiet || bad "synth 256 failed"
if "$odgs" map --log "$tmp/log256" --out "$tmp/track_map" --poses track --refine-iterations 20 --quiet \
     > "$tmp/map_out.txt" 2>&1; then
  r="$tmp/track_map/report.json"
  grep -q '"poses": "track"' "$r" || bad "report.json does not say the poses came from the front end"
  posed=$(grep -o '"posed": [0-9]*' "$r" | head -1 | grep -o '[0-9]*$')
  [ "$posed" = "24" ] || bad "odgs map --poses track posed '$posed' of 24 frames"
  ate=$(grep '"trajectory": ' "$r" | grep -o '"ate_rmse_percent_of_path": [0-9.e-]*' | grep -o '[0-9.e-]*$')
  [ -n "$ate" ] && awk -v a="$ate" 'BEGIN { exit !(a < 1.5) }' || bad "odgs map --poses track: ATE '$ate' % of the path (want < 1.5; measured 0.51)"
  [ "$(wc -l < "$tmp/track_map/trajectory.tum")" -ge 24 ] || bad "trajectory.tum has fewer than 24 poses"
else
  bad "odgs map --poses track failed: $(tail -5 "$tmp/map_out.txt")"
fi

# odgs devices --json is JSON (nlohmann), here of a folder without cameras.
mkdir -p "$tmp/nodev"
"$odgs" devices --json --dev-dir "$tmp/nodev" > "$tmp/devices.json" || bad "odgs devices --json failed"
python3 -c 'import json, sys; d = json.load(open(sys.argv[1])); assert d == {"devices": []}, d' "$tmp/devices.json" ||
  bad "odgs devices --json is not {\"devices\": []}: $(cat "$tmp/devices.json")"

[ "$fail" -eq 0 ] && echo "cli contract test passed"
exit "$fail"
