// bench.md: the tables of bench.json, for a reader (README's results section is made from it).
#include "report.h"

#include <cmath>
#include <cstdio>
#include <functional>
#include <sstream>

#include "runner.h"

namespace odgs::bench {

namespace {

struct Column {
  const char* title;
  const char* key;
  int decimals;  // -1: the value as text
};

std::string text_cell(const Json& row, const std::string& key) {
  if (!row.contains(key) || row[key].is_null()) return "-";
  if (row[key].is_string()) return row[key].get<std::string>();
  return row[key].dump();
}

void table(std::ostringstream& md, const Json& rows, const std::vector<Column>& cols,
           const std::function<bool(const Json&)>& keep) {
  md << "|";
  for (const Column& c : cols) md << ' ' << c.title << " |";
  md << "\n|";
  for (std::size_t i = 0; i < cols.size(); ++i) md << "---|";
  md << '\n';
  for (const Json& r : rows) {
    if (!keep(r)) continue;
    md << "|";
    if (r.contains("error")) {
      md << ' ' << text_cell(r, cols[0].key) << " | failed: " << r["error"].get<std::string>() << " |";
      for (std::size_t i = 2; i < cols.size(); ++i) md << " |";
      md << '\n';
      continue;
    }
    for (const Column& c : cols) md << ' ' << (c.decimals < 0 ? text_cell(r, c.key) : cell(r, c.key, c.decimals)) << " |";
    md << '\n';
  }
  md << '\n';
}

bool has(const Json& bench, const std::string& section) { return !section_rows(bench, section).empty(); }

std::string counter_cell(const Json& row, const std::string& counter, int decimals) {
  if (!row.contains("counters")) return "-";
  return cell(row["counters"], counter, decimals);
}

void micro_table(std::ostringstream& md, const Json& rows, const std::vector<std::pair<std::string, int>>& counters) {
  md << "| benchmark | real ms (median) | CPU ms | repetitions | label |";
  for (const auto& c : counters) md << ' ' << c.first << " |";
  md << "\n|---|---|---|---|---|";
  for (std::size_t i = 0; i < counters.size(); ++i) md << "---|";
  md << '\n';
  for (const Json& r : rows) {
    if (r.contains("error")) {
      md << "| " << text_cell(r, "name") << " | failed: " << r["error"].get<std::string>() << " |\n";
      continue;
    }
    if (r.contains("skipped")) {
      md << "| " << text_cell(r, "name") << " | skipped: " << r["skipped"].get<std::string>() << " |\n";
      continue;
    }
    md << "| " << text_cell(r, "name") << " | " << cell(r, "real_time_ms", 2) << " | " << cell(r, "cpu_time_ms", 2)
       << " | " << cell(r, "repetitions", 0) << " | " << text_cell(r, "label") << " |";
    for (const auto& c : counters) md << ' ' << counter_cell(r, c.first, c.second) << " |";
    md << '\n';
  }
  md << '\n';
}

}  // namespace

std::string cell(const Json& row, const std::string& key, int decimals) {
  if (!row.is_object() || !row.contains(key) || !row[key].is_number()) return "-";
  const double v = row[key].get<double>();
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string bench_markdown(const Json& b) {
  std::ostringstream md;
  const Json& m = b["machine"];
  md << "# odgs bench\n\n";
  md << "Machine: " << text_cell(m, "cpu_model") << ", " << text_cell(m, "hardware_threads")
     << " hardware threads, rasterizer ISA " << text_cell(m, "rasterizer_isa") << "; " << text_cell(m, "build_type")
     << " build of " << text_cell(m, "git_revision") << (m.value("git_dirty", false) ? " (uncommitted changes)" : "")
     << "; " << text_cell(m, "date_utc") << ". Load average (1 min) " << cell(b["load_average_before"], "1min", 2)
     << " before, " << cell(b["load_average_after"], "1min", 2) << " after; " << cell(b, "seconds", 0) << " s in all"
     << (b["options"].value("quick", false) ? " (--quick: tiny budgets, figures not comparable)" : "")
     << (b.value("interrupted", false) ? "; INTERRUPTED" : "") << ".\n\n";
  md << "Logs: ";
  for (const Json& l : b["options"]["logs"]) md << '`' << l.get<std::string>() << "` ";
  md << "\n\n";
  if (has(b, "train")) {
    md << "## Trainer: held-out quality against training time (`odgs train --budget-seconds`)\n\n";
    table(md, section_rows(b, "train"),
          {{"log", "log", -1}, {"trainer", "trainer", -1}, {"budget (s)", "budget_s", 0}, {"iterations", "iterations", 0},
           {"s/it", "seconds_per_iteration", 3}, {"Gaussians", "num_gaussians", 0}, {"PSNR", "psnr", 2},
           {"SSIM", "ssim", 4}, {"WS-PSNR", "ws_psnr", 2}, {"persp PSNR", "persp_psnr", 2},
           {"depth median rel. error", "depth_median_rel_error", 4}},
          [](const Json& r) { return r.value("series", "") == "time_budget"; });
    md << "## Trainer: held-out quality against the Gaussian budget (ODGS, `--max-gaussians`)\n\n";
    table(md, section_rows(b, "train"),
          {{"log", "log", -1}, {"cap", "max_gaussians", 0}, {"budget (s)", "budget_s", 0},
           {"iterations", "iterations", 0}, {"Gaussians", "num_gaussians", 0}, {"PSNR", "psnr", 2}, {"SSIM", "ssim", 4},
           {"persp PSNR", "persp_psnr", 2}},
          [](const Json& r) { return r.value("series", "") == "gaussian_budget"; });
  }
  if (has(b, "track")) {
    md << "## Front end: ATE against tracking speed (`odgs track`, medians over repeats)\n\n";
    table(md, section_rows(b, "track"),
          {{"log", "log", -1}, {"setting", "setting", -1}, {"ATE (m)", "ate_rmse_m", 4},
           {"ATE (% of path)", "ate_percent_of_path", 3}, {"tracked after init", "tracked_fraction_after_init", 3},
           {"track ms", "tracking_ms_median", 1}, {"CPU ms", "tracking_cpu_ms_median", 1},
           {"FPS", "tracking_fps_median", 1}, {"FPS with mapping", "fps_including_mapping", 1},
           {"keyframes", "keyframes", 0}, {"repeats", "repeats", 0}},
          [](const Json&) { return true; });
  }
  if (has(b, "map")) {
    md << "## Mapping node (`odgs map`): quality against the real-time factor\n\n"
       << "Real-time factor: the log's duration over the node's whole wall time (refinement and evaluation "
          "included); online: over the streaming part alone.\n\n";
    const auto all = [](const Json&) { return true; };
    table(md, section_rows(b, "map"),
          {{"log", "log", -1}, {"mode", "mode", -1}, {"speed", "speed", 1}, {"frames", "frames_read", 0},
           {"ATE (% of path)", "ate_percent_of_path", 3}, {"PSNR", "psnr", 2}, {"SSIM", "ssim", 4},
           {"persp PSNR", "persp_psnr", 2}, {"depth median", "depth_median_rel_error", 4},
           {"Gaussians", "gaussians", 0}, {"queue drops", "mapper_queue_drops", 0}, {"wall (s)", "total_wall_s", 1},
           {"real-time factor", "realtime_factor", 3}, {"online RTF", "online_realtime_factor", 3}},
          all);
    md << "### Per-stage latency (medians)\n\n";
    table(md, section_rows(b, "map"),
          {{"log", "log", -1}, {"mode", "mode", -1}, {"tracking ms", "tracking_ms_median", 1},
           {"online FPS", "online_fps", 2},
           {"mapping ms / frame", "mapping_frame_ms_median", 1}, {"mapping ms / keyframe", "mapping_keyframe_ms_median", 1},
           {"refine (s)", "refine_s", 1}, {"held-out pose refine (s)", "pose_refine_held_out_s", 1},
           {"eval (s)", "eval_s", 1}, {"peak RSS (MB)", "peak_rss_mb", 0}},
          all);
  }
  if (has(b, "raster")) {
    md << "## Rasterizer micro-benchmarks (`bench_rasterizer`, median of repetitions)\n\n";
    micro_table(md, section_rows(b, "raster"), {{"visible", 0}, {"pairs_per_call", 0}, {"peak_rss_MB", 0}});
  }
  if (has(b, "serve")) {
    md << "## Render service latency (`bench_serve`, median of repetitions)\n\n";
    Json micro = Json::array(), served = Json::array();
    for (const Json& r : section_rows(b, "serve")) (r.value("kind", "") == "node_with_clients" ? served : micro).push_back(r);
    micro_table(md, micro, {{"render_ms", 2}, {"answer_bytes", 0}, {"items_per_second", 1}});
    if (!served.empty()) {
      md << "### The node in real time while clients render (`odgs map --realtime --serve`)\n\n"
         << "Each client asks for 320x240 pinhole depth16 views nonstop; the node's figures come from its "
            "report.json.\n\n";
      table(md, served,
            {{"log", "log", -1}, {"clients", "clients", 0}, {"answered", "requests_answered", 0},
             {"errors", "request_errors", 0}, {"503 before the first map", "answers_503_before_first_map", 0},
             {"request ms (median)", "request_ms_median", 1}, {"renders / s", "renders_per_s", 1},
             {"tracking ms (median)", "tracking_ms_median", 1}, {"tracking ms (p90)", "tracking_ms_p90", 1},
             {"queue drops", "mapper_queue_drops", 0}, {"mailbox overwrites", "source_mailbox_overwrites", 0},
             {"mapper iterations", "mapper_iterations", 0}, {"held-out PSNR", "psnr", 2}},
            [](const Json&) { return true; });
    }
  }
  if (has(b, "peer")) {
    md << "## Against OpenSplat's CPU trainer (the spheres ring, OpenSplat's -n N schedule, 160x120)\n\n"
       << "Held-out loss = 0.8 L1 + 0.2 D-SSIM (OpenSplat's validation loss); OpenSplat's own figures on "
          "this scene are in README.md.\n\n";
    table(md, section_rows(b, "peer"),
          {{"held-out camera", "held_out_camera", 0}, {"iterations", "iterations", 0},
           {"train views", "num_train_views", 0}, {"Gaussians", "num_gaussians", 0}, {"held-out loss", "loss", 4},
           {"PSNR", "psnr", 2}, {"SSIM", "ssim", 4}, {"seconds", "train_seconds", 1}},
          [](const Json&) { return true; });
  }
  if (b.contains("plots") && !b["plots"].empty()) {
    md << "## Plots\n\n";
    for (const Json& p : b["plots"]) md << "![" << p["title"].get<std::string>() << "](" << p["file"].get<std::string>() << ")\n\n";
  }
  return md.str();
}

}  // namespace odgs::bench
