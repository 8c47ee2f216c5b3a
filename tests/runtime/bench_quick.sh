#!/usr/bin/env bash
# odgs bench --quick on the bundled default scene: bench.json, bench.md and the plots exist,
# every section has its rows, no run failed, and every figure a table or plot reads is a
# finite number (not their speeds: those depend on the machine).
#   bench_quick.sh ODGS [--only SECTIONS]  (CMake passes --only without the Google Benchmark programs)
set -euo pipefail
odgs=$1
shift
source "$(dirname "$0")/script_lib.sh"
# Said, not silent: without the Google Benchmark programs CMake passes --only without raster, serve.
(($#)) && echo "bench quick test: raster and serve are not run (Google Benchmark programs not built): $*"
"$odgs" bench --quick --out "$tmp/bench" "$@" > "$tmp/bench.log" 2>&1 || { cat "$tmp/bench.log"; echo "FAIL: odgs bench --quick exited $?" >&2; exit 1; }
python3 - "$tmp/bench" "$@" <<'PY' || { tail -n 30 "$tmp/bench.log"; exit 1; }
import json, math, os, sys
out = sys.argv[1]
sections = ["train", "track", "map", "raster", "serve", "peer"]
if len(sys.argv) > 3 and sys.argv[2] == "--only":
    sections = sys.argv[3].split(",")
b = json.load(open(os.path.join(out, "bench.json")))
errors = []
def need(cond, what):
    if not cond: errors.append(what)
def finite(row, key, where):
    v = row.get(key)
    need(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v), f"{where}: {key} = {v!r} is not a finite number")
for k in ["cpu_model", "hardware_threads", "rasterizer_isa", "date_utc", "git_revision", "build_type", "compiler"]:
    need(k in b["machine"], f"machine.{k} missing")
need(b["machine"]["build_type"] in ("Release", "RelWithDebInfo"), "not a Release build")
for k in ["load_average_before", "load_average_after"]:
    need(isinstance(b.get(k), dict) and all(math.isfinite(v) for v in b[k].values()), f"{k} missing")
need(b.get("warmup", {}).get("page_cache_bytes", 0) > 0, "no page-cache warm-up recorded")
need(b["failures"] == 0 and not b["interrupted"], f"failures {b['failures']}, interrupted {b['interrupted']}")
required = {
    "train": ["budget_s", "iterations", "seconds_per_iteration", "train_seconds", "num_gaussians", "psnr", "ssim",
              "ws_psnr", "persp_psnr", "depth_median_rel_error", "wall_s"],
    "track": ["ate_rmse_m", "ate_percent_of_path", "tracking_ms_median", "tracking_cpu_ms_median",
              "tracking_fps_median", "fps_including_mapping", "tracked_fraction_after_init", "keyframes"],
    "map": ["frames_read", "ate_percent_of_path", "psnr", "ssim", "persp_psnr", "depth_median_rel_error", "gaussians",
            "tracking_ms_median", "mapping_keyframe_ms_median", "online_wall_s", "total_wall_s", "realtime_factor",
            "online_realtime_factor", "log_duration_s", "mapper_queue_drops", "tracking_fps_median", "online_fps"],
    "raster": ["real_time_ms", "cpu_time_ms", "repetitions"],
    "serve": ["real_time_ms", "cpu_time_ms", "repetitions"],
    "peer": ["num_gaussians", "loss", "psnr", "ssim", "train_seconds", "num_train_views"],
    "node_with_clients": ["clients", "requests_answered", "request_errors", "request_ms_median", "renders_per_s",
                          "tracking_ms_median", "tracking_ms_p90", "mapper_queue_drops", "psnr", "frames_read"],
}
# A sanitizer build (ODGS_SLOW_BUILD=1, set by CMake) is too slow for real time: its real-time
# node runs may track too few frames for an ATE; said, not silently skipped.
slow = os.environ.get("ODGS_SLOW_BUILD", "") not in ("", "0")
realtime_optional = {"ate_percent_of_path"} if slow else set()
if slow:
    print("bench quick test: sanitizer build: the real-time map rows' ATE is not required")
for s in sections:
    need(s in b["sections"], f"section {s} missing")
    if s not in b["sections"]:
        continue
    sec = b["sections"][s]
    finite(sec, "seconds", s)
    need(len(sec["rows"]) > 0, f"{s}: no rows")
    for i, r in enumerate(sec["rows"]):
        need("error" not in r, f"{s}[{i}] failed: {r.get('error')}")
        kind = r.get("kind", s)
        for k in required[kind]:
            if s == "map" and r.get("mode") == "realtime" and k in realtime_optional and r.get(k) is None:
                continue
            finite(r, k, f"{s}[{i}]")
if "train" in sections:
    series = {r["series"] for r in b["sections"]["train"]["rows"]}
    need(series == {"time_budget", "gaussian_budget"}, f"train series {series}")
    trainers = {r["camera_model"] for r in b["sections"]["train"]["rows"]}
    need(trainers == {"erp", "cubemap"}, f"trainers {trainers}")
if "serve" in sections:
    served = [r for r in b["sections"]["serve"]["rows"] if r.get("kind") == "node_with_clients"]
    need(len(served) == 1 and served[0].get("requests_answered", 0) > 0 and served[0].get("request_errors") == 0,
         f"the node with a client: {served}")
if "map" in sections:
    modes = [r["mode"] for r in b["sections"]["map"]["rows"]]
    need(modes == ["deterministic", "realtime"], f"map modes {modes}")
md = open(os.path.join(out, "bench.md")).read()
for s, title in {"train": "## Trainer", "track": "## Front end", "map": "## Mapping node", "raster": "## Rasterizer",
                 "serve": "## Render service", "peer": "## Against OpenSplat"}.items():
    if s in sections:
        need(title in md, f"bench.md has no '{title}' table")
expected_plots = {"train": ["train_psnr_vs_time", "train_psnr_vs_gaussians"], "track": ["track_ate_vs_fps"],
                  "map": ["map_quality_vs_rtf", "map_stage_latency"], "raster": ["raster_latency"]}
drawn = {os.path.basename(p["file"])[:-4] for p in b["plots"]}
for s, names in expected_plots.items():
    if s not in sections:
        continue
    for n in names:
        need(n in drawn, f"plot {n} not drawn")
        f = os.path.join(out, "plots", n + ".png")
        need(os.path.exists(f) and open(f, "rb").read(4) == b"\x89PNG", f"{f} is not a PNG")
        need(f"(plots/{n}.png)" in md, f"bench.md does not show {n}")
if errors:
    print("FAIL: " + "\nFAIL: ".join(errors), file=sys.stderr)
    sys.exit(1)
print(f"bench quick test passed ({b['seconds']:.0f} s, sections {', '.join(sections)})")
PY
# --report-only writes bench.md and the plots again from bench.json alone.
rm -f "$tmp/bench/bench.md" "$tmp/bench/plots/"*.png
"$odgs" bench --report-only --out "$tmp/bench" > "$tmp/report.log" 2>&1 || bad "--report-only failed: $(tail -3 "$tmp/report.log")"
grep -q "## Front end" "$tmp/bench/bench.md" || bad "--report-only wrote no bench.md tables"
ls "$tmp/bench/plots/"*.png > /dev/null 2>&1 || bad "--report-only drew no plots"
if "$odgs" bench --report-only --quick --out "$tmp/bench" 2> "$tmp/err0.txt"; then bad "--report-only accepted --quick"; fi
grep -q "takes only --out, not --quick" "$tmp/err0.txt" || bad "no clear error for --report-only --quick: $(cat "$tmp/err0.txt")"
# Bad input is refused before any run, naming the flag.
if "$odgs" bench --only train,bogus --out "$tmp/bad" 2> "$tmp/err.txt"; then bad "odgs bench accepted --only bogus"; fi
grep -q "unknown section 'bogus'" "$tmp/err.txt" || bad "no clear error for --only bogus: $(cat "$tmp/err.txt")"
if "$odgs" bench --data "$tmp/nowhere" --out "$tmp/bad" 2> "$tmp/err2.txt"; then bad "odgs bench accepted a missing log"; fi
grep -q "nowhere.*not a 360VO-style log" "$tmp/err2.txt" || bad "no clear error for a missing log: $(cat "$tmp/err2.txt")"
if "$odgs" bench --quick --budgets 5,x --out "$tmp/bad" 2> "$tmp/err3.txt"; then bad "odgs bench accepted --budgets 5,x"; fi
grep -q "budgets: 'x' is not a number" "$tmp/err3.txt" || bad "no clear error for --budgets x: $(cat "$tmp/err3.txt")"
exit $fail
