// PNG plots of odgs bench: gnuplot scripts and their data, written to OUT/plots/ (kept, so a
// reader can restyle a plot without re-running the benchmark).
#include "plots.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "child_process.h"
#include "runner.h"

namespace fs = std::filesystem;

namespace odgs::bench {

namespace {

struct Point {
  double x, y;
  std::string label;
};
using Series = std::map<std::string, std::vector<Point>>;  // title -> points

bool finite_number(const Json& row, const std::string& key) { return std::isfinite(number_at(row, key)); }

Series collect(const Json& rows, const std::string& xkey, const std::string& ykey,
               const std::function<std::string(const Json&)>& series_of,
               const std::function<std::string(const Json&)>& label_of = nullptr) {
  Series s;
  for (const Json& r : rows) {
    if (r.contains("error") || !finite_number(r, xkey) || !finite_number(r, ykey)) continue;
    const std::string name = series_of(r);
    if (name.empty()) continue;
    s[name].push_back({r[xkey].get<double>(), r[ykey].get<double>(), label_of ? label_of(r) : ""});
  }
  for (auto& [name, pts] : s)
    std::sort(pts.begin(), pts.end(), [](const Point& a, const Point& b) { return a.x < b.x; });
  return s;
}

std::string gp_quote(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o + "\"";
}

class PlotWriter {
 public:
  PlotWriter(const std::string& out_dir, const std::string& gnuplot, std::ostream& progress, int* failures)
      : dir_(fs::path(out_dir) / "plots"), gnuplot_(gnuplot), progress_(progress), failures_(failures) {
    fs::create_directories(dir_ / "data");
  }
  const Json& drawn() const { return list_; }

  // The "plot ..." clause of one panel: a line (and labelled points) per series.
  std::string series_clause(const std::string& plot, const Series& series, bool labels, bool lines) {
    std::ostringstream p;
    int k = 0;
    for (const auto& [title, pts] : series) {
      const fs::path data = dir_ / "data" / (plot + "_" + std::to_string(k) + ".dat");
      std::ofstream d(data);
      d << "# x y label (" << title << ")\n";
      for (const Point& q : pts) d << q.x << ' ' << q.y << ' ' << gp_quote(q.label.empty() ? "." : q.label) << '\n';
      p << (k ? ", " : "plot ") << gp_quote(data.string()) << " using 1:2 with " << (lines ? "linespoints" : "points")
        << " lw 2 pt 7 ps 1.2 title " << gp_quote(title);
      if (labels)
        p << ", " << gp_quote(data.string()) << " using 1:2:3 with labels offset 0.6,0.6 left font ',8' notitle";
      ++k;
    }
    return p.str();
  }

  // Runs a script that draws plots/<name>.png; records it in `list` when gnuplot succeeds.
  void draw(const std::string& name, const std::string& title, const std::string& body) {
    const fs::path png = dir_ / (name + ".png");
    const fs::path script = dir_ / (name + ".gp");
    {
      std::ofstream gp(script);
      gp << "set terminal pngcairo size 1000,640 font 'sans,11'\nset output " << gp_quote(png.string())
         << "\nset termoption noenhanced\nset grid\nset key below\nset title " << gp_quote(title) << '\n'
         << body << '\n';
    }
    std::error_code ec;
    fs::remove(png, ec);
    const std::string log = (dir_ / (name + ".log")).string();
    fs::remove(log, ec);
    const ChildResult r = run_child({gnuplot_, script.string()}, log);
    if (r.exit_code != 0 || !fs::exists(png)) {
      ++*failures_;
      progress_ << "bench: FAILED plot " << name << ": gnuplot exit " << r.exit_code << ": " << tail_of_file(log, 1)
               << " (script " << script.string() << ")\n";
      return;
    }
    list_.push_back({{"title", title}, {"file", "plots/" + name + ".png"}, {"script", "plots/" + name + ".gp"}});
    progress_ << "bench: plot " << png.string() << '\n';
  }

  // Clustered bars: one cluster per row (its label), one bar per column; drawn when any row.
  void draw_bars(const std::string& name, const std::string& title, const std::string& style,
                 const std::vector<std::string>& columns, const std::vector<std::pair<std::string, std::vector<double>>>& rows) {
    if (rows.empty()) return;
    const fs::path data = dir_ / "data" / (name + ".dat");
    {
      std::ofstream d(data);
      d << "# label";
      for (const std::string& c : columns) d << " | " << c;
      d << '\n';
      for (const auto& [label, values] : rows) {
        d << gp_quote(label);
        for (double v : values) d << ' ' << (std::isfinite(v) ? v : 0.0);
        d << '\n';
      }
    }
    std::ostringstream p;
    p << "set style data histograms\nset style fill solid 0.8 border -1\n" << style << '\n';
    for (std::size_t c = 0; c < columns.size(); ++c)
      p << (c ? ", " : "plot ") << gp_quote(data.string()) << " using " << c + 2 << (c == 0 ? ":xtic(1)" : "")
        << " title " << gp_quote(columns[c]);
    draw(name, title, p.str());
  }

 private:
  fs::path dir_;
  std::string gnuplot_;
  std::ostream& progress_;
  int* failures_;
  Json list_ = Json::array();
};

std::string map_label(const Json& r) {
  std::ostringstream l;
  l << r["mode"].get<std::string>();
  if (r["speed"].is_number()) l << " x" << r["speed"].get<double>();
  return l.str();
}

void draw_train_plots(PlotWriter& w, const Json& train) {
  const Series by_time = collect(train, "train_seconds", "psnr", [](const Json& r) {
    return r.value("series", "") == "time_budget" ? r["log"].get<std::string>() + ", " + r["trainer"].get<std::string>()
                                                   : "";
  });
  if (!by_time.empty())
    w.draw("train_psnr_vs_time", "Held-out PSNR against training time (odgs train)",
           "set xlabel 'training time (s)'\nset ylabel 'held-out PSNR (dB)'\nset logscale x\n" +
               w.series_clause("train_psnr_vs_time", by_time, false, true));
  const Series by_count = collect(train, "num_gaussians", "psnr", [](const Json& r) {
    return r.value("series", "") == "gaussian_budget" ? r["log"].get<std::string>() + ", ODGS" : "";
  });
  if (!by_count.empty())
    w.draw("train_psnr_vs_gaussians", "Held-out PSNR against the Gaussian count (equal time budget)",
           "set xlabel 'Gaussians'\nset ylabel 'held-out PSNR (dB)'\nset logscale x\n" +
               w.series_clause("train_psnr_vs_gaussians", by_count, false, true));
}

void draw_track_plot(PlotWriter& w, const Json& track) {
  const Series s = collect(
      track, "tracking_fps_median", "ate_percent_of_path", [](const Json& r) { return r["log"].get<std::string>(); },
      [](const Json& r) { return r["setting"].get<std::string>(); });
  if (!s.empty())
    w.draw("track_ate_vs_fps", "Front end: ATE against tracking FPS (odgs track)",
           "set xlabel 'tracking FPS (median)'\nset ylabel 'ATE RMSE (% of path, Sim(3))'\n" +
               w.series_clause("track_ate_vs_fps", s, true, false));
}

void draw_map_plots(PlotWriter& w, const Json& map) {
  const auto by_log = [](const Json& r) { return r["log"].get<std::string>(); };
  const Series psnr = collect(map, "realtime_factor", "psnr", by_log, map_label);
  const Series ate = collect(map, "realtime_factor", "ate_percent_of_path", by_log, map_label);
  if (!psnr.empty() || !ate.empty())
    w.draw("map_quality_vs_rtf", "Mapping node: quality against the real-time factor (odgs map)",
           "unset title\nset multiplot layout 1,2 title 'Mapping node (odgs map): quality against the real-time "
           "factor'\nset xlabel 'real-time factor (log duration / wall time)'\nset ylabel 'held-out PSNR (dB)'\n" +
               (psnr.empty() ? "" : w.series_clause("map_psnr_vs_rtf", psnr, true, false)) +
               "\nset ylabel 'ATE RMSE (% of path)'\n" +
               (ate.empty() ? "" : w.series_clause("map_ate_vs_rtf", ate, true, false)) + "\nunset multiplot");
  std::vector<std::pair<std::string, std::vector<double>>> stages;
  for (const Json& r : map)
    if (!r.contains("error") && finite_number(r, "tracking_ms_median"))
      stages.push_back({r["log"].get<std::string>() + " " + map_label(r),
                        {number_at(r, "tracking_ms_median"), number_at(r, "mapping_frame_ms_median"),
                         number_at(r, "mapping_keyframe_ms_median")}});
  w.draw_bars("map_stage_latency", "Mapping node: per-stage latency (median ms)",
              "set style histogram clustered gap 1\nset ylabel 'median latency (ms)'\nset xtics rotate by -20\n"
              "set yrange [0:*]",
              {"tracking", "mapping (frame)", "mapping (keyframe)"}, stages);
}

void draw_raster_plot(PlotWriter& w, const Json& raster) {
  std::vector<std::pair<std::string, std::vector<double>>> bars;
  for (const Json& r : raster) {
    if (!finite_number(r, "real_time_ms")) continue;
    std::string name = r["name"].get<std::string>();
    if (name.rfind("BM_", 0) == 0) name = name.substr(3);
    const auto rt = name.find("/real_time");
    if (rt != std::string::npos) name = name.substr(0, rt);
    bars.push_back({name, {r["real_time_ms"].get<double>()}});
  }
  w.draw_bars("raster_latency", "CPU rasterizer: time per call (median ms)",
              "set key off\nset ylabel 'ms per call'\nset xtics rotate by -45 font ',8'\nset logscale y\n"
              "set bmargin 14\nset rmargin 12",
              {"real time"}, bars);
}

}  // namespace

Json draw_plots(const Json& bench, const std::string& out_dir, std::ostream& progress, int* failures) {
  const std::string gnuplot = command_output("command -v gnuplot");
  if (gnuplot.empty()) {
    ++*failures;
    progress << "bench: FAILED plots: gnuplot not found (install gnuplot-nox, which tools/setup.sh does, or pass "
                "--no-plots)\n";
    return Json::array();
  }
  PlotWriter w(out_dir, gnuplot, progress, failures);
  draw_train_plots(w, section_rows(bench, "train"));
  draw_track_plot(w, section_rows(bench, "track"));
  draw_map_plots(w, section_rows(bench, "map"));
  draw_raster_plot(w, section_rows(bench, "raster"));
  return w.drawn();
}

}  // namespace odgs::bench
