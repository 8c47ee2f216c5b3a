#!/usr/bin/env bash
# Headless re-render for navigation through the CLI, on a map made from a generated log:
#  - `odgs render --poses FILE.tum --depth`: one PNG, a 16-bit depth PNG and a float32 depth
#    with its sidecar per pose, renders.json listing them, sizes that match the camera;
#  - `odgs serve --port 0`: GET /map and POST /render over a real socket (bash /dev/tcp, no
#    client needed), a bad request answered 400 with its reason, Ctrl-C stops it with exit 0.
set -uo pipefail
odgs=$1
source "$(dirname "$0")/script_lib.sh"

tiny_log "$tmp/log"
"$odgs" map --log "$tmp/log" --out "$tmp/m" --poses gt --refine-iterations 20 --quiet > "$tmp/map.txt" 2>&1 ||
  { echo "odgs map failed: $(tail -3 "$tmp/map.txt")" >&2; exit 1; }

# --- batch ---------------------------------------------------------------------------------
"$odgs" render --map "$tmp/m/map.ply" --poses "$tmp/m/trajectory.tum" --pinhole 30 30 32 24 64 48 --depth z \
  --out "$tmp/r" > "$tmp/render.txt" 2>&1 || bad "odgs render --poses failed: $(tail -3 "$tmp/render.txt")"
n=$(grep -vc '^#' "$tmp/m/trajectory.tum")
[ "$(ls "$tmp/r"/*.depth.png 2> /dev/null | wc -l)" -eq "$n" ] || bad "want $n depth PNGs in $tmp/r: $(ls "$tmp/r" | head)"
[ "$(ls "$tmp/r"/*.depth.f32 2> /dev/null | wc -l)" -eq "$n" ] || bad "want $n float32 depth files"
# Named by the timestamps as trajectory.tum writes them.
for stamp in $(grep -v '^#' "$tmp/m/trajectory.tum" | awk '{print $1}'); do
  [ -f "$tmp/r/$stamp.png" ] && [ -f "$tmp/r/$stamp.depth.png" ] || bad "no $stamp.png / $stamp.depth.png in $tmp/r: $(ls "$tmp/r" | head -3)"
done
f32=$(ls "$tmp/r"/*.depth.f32 | head -1)
[ "$(stat -c %s "$f32")" -eq $((64 * 48 * 4)) ] || bad "$f32 is $(stat -c %s "$f32") bytes, want 64 x 48 x 4"
grep -q '"depth": "z"' "${f32%.f32}.json" || bad "sidecar does not say z-depth"
grep -q '"statistic": "median"' "${f32%.f32}.json" || bad "sidecar does not say the default median depth"
grep -q '"depth_statistic": "median"' "$tmp/r/renders.json" || bad "renders.json does not say the depth statistic"
# --depth-statistic expected: a different depth of the same views (the map's layers blend).
"$odgs" render --map "$tmp/m/map.ply" --poses "$tmp/m/trajectory.tum" --pinhole 30 30 32 24 64 48 --depth \
  --depth-statistic expected --depth-format f32 --out "$tmp/re" > "$tmp/render_e.txt" 2>&1 ||
  bad "odgs render --depth-statistic expected failed: $(tail -3 "$tmp/render_e.txt")"
grep -q '"statistic": "expected"' "$tmp/re/$(basename "${f32%.f32}").json" || bad "sidecar does not say expected depth"
"$odgs" render --map "$tmp/m/map.ply" --poses "$tmp/m/trajectory.tum" --pinhole 30 30 32 24 64 48 --depth \
  --depth-format f32 --out "$tmp/rm" > /dev/null 2>&1 || bad "odgs render --depth (range) failed"
cmp -s "$tmp/rm/$(basename "$f32")" "$tmp/re/$(basename "$f32")" && bad "median and expected depth are byte-identical"
out=$("$odgs" render --map "$tmp/m/map.ply" --poses "$tmp/m/trajectory.tum" --erp 64 --depth --depth-statistic mean \
  --out "$tmp/rx" 2>&1) && bad "--depth-statistic mean accepted"
echo "$out" | grep -q -- "--depth-statistic: 'mean' is not a depth statistic" || bad "unclear error for --depth-statistic mean: $out"
# --via-erp: the same views through an ERP render (renders.json says so); only for pinhole views.
"$odgs" render --map "$tmp/m/map.ply" --poses "$tmp/m/trajectory.tum" --pinhole 30 30 32 24 64 48 --via-erp 2 \
  --out "$tmp/rv" > "$tmp/render_v.txt" 2>&1 || bad "odgs render --via-erp 2 failed: $(tail -3 "$tmp/render_v.txt")"
grep -q '"via_erp": 2' "$tmp/rv/renders.json" || bad "renders.json does not say via_erp 2"
grep -q '"via_erp": 0' "$tmp/r/renders.json" || bad "renders.json does not say via_erp 0 for the direct views"
stamp=$(basename "${f32%.depth.f32}")
cmp -s "$tmp/rv/$stamp.png" "$tmp/r/$stamp.png" && bad "the via-ERP view is byte-identical to the direct one"
out=$("$odgs" render --map "$tmp/m/map.ply" --poses "$tmp/m/trajectory.tum" --erp 64 --via-erp 2 --out "$tmp/rx" 2>&1) &&
  bad "--via-erp with --erp accepted"
echo "$out" | grep -q -- "--via-erp is for --pinhole views" || bad "unclear error for --via-erp with --erp: $out"
out=$("$odgs" render --map "$tmp/m/map.ply" --poses "$tmp/m/trajectory.tum" --pinhole 30 30 32 24 64 48 --via-erp 9 \
  --out "$tmp/rx" 2>&1) && bad "--via-erp 9 accepted"
echo "$out" | grep -q "via_erp must be in \[0, 8\]" || bad "unclear error for --via-erp 9: $out"
grep -q '"width": 64' "${f32%.f32}.json" || bad "sidecar does not give the width"
grep -q '"views": ' "$tmp/r/renders.json" || bad "renders.json lists no views"
# 16-bit PNG: colour type 0 (grey) at bit depth 16 in the IHDR chunk (bytes 25 and 26).
png=$(ls "$tmp/r"/*.depth.png | head -1)
[ "$(od -An -tu1 -j24 -N2 "$png" | tr -s ' ')" = " 16 0" ] || bad "$png is not a 16-bit grey PNG"

# --- service -------------------------------------------------------------------------------
"$odgs" serve --map "$tmp/m/map.ply" --port 0 > "$tmp/serve.txt" 2> "$tmp/serve.err" &
bg_pid=$!
port=""
for _ in $(seq 100); do
  port=$(sed -n 's/.*listening on http:\/\/127\.0\.0\.1:\([0-9]*\).*/\1/p' "$tmp/serve.err")
  [ -n "$port" ] && break
  sleep 0.05
done
[ -n "$port" ] || bad "odgs serve printed no port: $(cat "$tmp/serve.txt" "$tmp/serve.err")"
# http METHOD PATH [BODY]: the whole response on stdout.
http() {
  exec 3<> "/dev/tcp/127.0.0.1/$port" || return 1
  printf '%s %s HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\nContent-Type: application/json\r\nContent-Length: %d\r\n\r\n%s' \
    "$1" "$2" "${#3}" "$3" >&3
  cat <&3
  exec 3>&-
}
if [ -n "$port" ]; then
  http GET /map "" > "$tmp/map.http"
  head -1 "$tmp/map.http" | grep -q "200" || bad "GET /map: $(head -1 "$tmp/map.http")"
  grep -q '"num_gaussians": [1-9]' "$tmp/map.http" || bad "GET /map gives no Gaussian count"
  grep -q '"scale": "metric"' "$tmp/map.http" || bad "GET /map: a --poses gt map's report.json says metric"
  http POST /render '{"T_wc": {"t": [1, 1, 1], "q": [0, 0, 0, 1]}, "camera": {"model": "erp", "width": 64}, "output": "depth16"}' \
    > "$tmp/render.http"
  head -1 "$tmp/render.http" | grep -q "200" || bad "POST /render: $(head -3 "$tmp/render.http")"
  grep -qa "Content-Type: image/png" "$tmp/render.http" || bad "POST /render did not answer a PNG"
  grep -qa "X-Odgs-Revision: 1" "$tmp/render.http" || bad "POST /render does not name the revision"
  # The compact spelling: depth32 of a 64 x 48 pinhole is 64 * 48 * 4 bytes of float32.
  http POST /render '{"pose": [4, 3, 1.2, 0, 0, 0, 1], "pinhole": [30, 30, 32, 24, 64, 48], "output": "depth32"}' \
    > "$tmp/f32.http"
  head -1 "$tmp/f32.http" | grep -q "200" || bad "POST /render (pose, pinhole): $(head -3 "$tmp/f32.http")"
  grep -qa "Content-Type: application/octet-stream" "$tmp/f32.http" || bad "depth32 is not application/octet-stream"
  grep -qa "Content-Length: $((64 * 48 * 4))" "$tmp/f32.http" || bad "depth32 of 64 x 48 is not $((64 * 48 * 4)) bytes"
  http POST /render '{"T_wc": {"t": [0, 0, 0], "q": [0, 0, 0, 1]}, "camera": {"model": "erp", "width": 63}}' > "$tmp/bad.http"
  head -1 "$tmp/bad.http" | grep -q "400" || bad "odd ERP width: $(head -1 "$tmp/bad.http")"
  grep -q "must be even" "$tmp/bad.http" || bad "odd ERP width: the answer does not say why"
fi
kill -INT "$bg_pid"
wait "$bg_pid"
rc=$?
bg_pid=""
[ "$rc" -eq 0 ] || bad "odgs serve exited $rc after Ctrl-C (want 0)"
grep -q "stopped after 4 requests (1 refused)" "$tmp/serve.txt" || bad "odgs serve summary: $(tail -1 "$tmp/serve.txt")"

# --- export: a smaller copy, still a map every command reads --------------------------------
"$odgs" export --map "$tmp/m/map.ply" --out "$tmp/small.ply" --sh-degree 1 --json "$tmp/export.json" > "$tmp/export.txt" ||
  bad "odgs export failed: $(tail -2 "$tmp/export.txt")"
python3 - "$tmp/export.json" "$tmp/small.ply" <<'PY' || bad "export.json / small.ply disagree"
import json, os, sys
j = json.load(open(sys.argv[1]))
assert j["sh_degree_in"] == 3 and j["sh_degree_out"] == 1, j
assert j["bytes_per_gaussian_in"] == 248 and j["bytes_per_gaussian_out"] == 104, j
assert j["bytes_out"] == os.path.getsize(sys.argv[2]), j
header = open(sys.argv[2], "rb").read(4096).split(b"end_header\n")[0] + b"end_header\n"
assert j["bytes_out"] - len(header) == 104 * j["gaussians"], (j, len(header))
assert j["bytes_out"] < 0.45 * j["bytes_in"], j
PY
grep -q "f_rest_8$" <(head -c 2000 "$tmp/small.ply" | tr -d '\r') || bad "small.ply: not 9 f_rest properties"
grep -q "f_rest_9$" <(head -c 2000 "$tmp/small.ply") && bad "small.ply: more than SH degree 1"
"$odgs" render --map "$tmp/small.ply" --pose 0 0 0 0 0 0 1 --erp 64 --out "$tmp/small.png" > /dev/null ||
  bad "odgs render cannot read the export"

[ "$fail" -eq 0 ] && echo "render cli test passed"
exit "$fail"
