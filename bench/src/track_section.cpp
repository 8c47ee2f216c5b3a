// odgs bench, track section: `odgs track` at several front-end settings (features per frame,
// local BA window, detector), each repeated (medians of the timings), with ATE against the
// log's gt.txt computed here by the project's own evaluation (slam::evaluate_trajectory).
#include <cmath>
#include <filesystem>
#include <sstream>

#include "json.h"
#include "odgs/slam/trajectory_eval.h"
#include "runner.h"

namespace fs = std::filesystem;

namespace odgs::bench {

namespace {

struct TrackSetting {
  std::string name;
  std::vector<std::string> args;
};

std::vector<TrackSetting> track_settings(bool quick) {
  if (quick) return {{"features 800", {"--features", "800"}}, {"features 1500", {"--features", "1500"}}};
  return {{"features 800", {"--features", "800"}},
          {"features 1500", {"--features", "1500"}},
          {"features 2500", {"--features", "2500"}},
          {"features 1500, BA window 3", {"--features", "1500", "--ba-window", "3"}},
          {"features 1500, BA window 10", {"--features", "1500", "--ba-window", "10"}},
          {"features 1500, no BA", {"--features", "1500", "--no-ba"}},
          {"features 1500, cube detector", {"--features", "1500", "--detector", "cube"}}};
}

std::string tag_of(const std::string& name) {
  std::string t;
  for (char c : name) t += std::isalnum(static_cast<unsigned char>(c)) ? c : '_';
  return t;
}

// ATE of OUT/trajectory.tum against LOG/gt.txt (null fields when the log has none).
void add_ate(const fs::path& run, const std::string& log, Json& row) {
  const fs::path gt = fs::path(log) / "gt.txt";
  if (!fs::exists(gt)) {
    row["ate_rmse_m"] = nullptr;
    row["ate_percent_of_path"] = nullptr;
    return;
  }
  slam::EvalOptions eo;
  const auto est = slam::read_trajectory_any((run / "trajectory.tum").string());
  const auto truth = slam::read_trajectory_any(gt.string());
  const slam::TrajectoryErrors e = slam::evaluate_trajectory(est, truth, eo);
  row["ate_rmse_m"] = runtime::number_or_null(e.ate_rmse_m);
  row["ate_percent_of_path"] = runtime::number_or_null(e.ate_rmse_percent);
  row["fraction_with_pose"] = e.fraction_with_pose;
}

Json track_setting(Runner& runner, const std::string& log, const TrackSetting& s) {
  const std::string name = log_name(log);
  const int repeats = runner.options().repeats;
  Json row;
  row["log"] = name;
  row["setting"] = s.name;
  row["repeats"] = repeats;
  std::vector<double> ms, cpu_ms, fps, with_mapping, wall;
  Json last;
  fs::path dir;
  for (int r = 0; r < repeats && !runner.stopped(); ++r) {
    dir = runner.run_dir("track", name, tag_of(s.name) + "_" + std::to_string(r));
    std::vector<std::string> args = {"track", "--log", log, "--out", dir.string(), "--quiet"};
    args.insert(args.end(), s.args.begin(), s.args.end());
    Json run;
    const std::string label = "track " + name + " " + s.name + " (" + std::to_string(r + 1) + "/" +
                              std::to_string(repeats) + ")";
    if (!runner.run_odgs(label, args, dir, false, run)) {
      row["error"] = run["error"];
      row["log"] = run["log"];
      return row;
    }
    try {
      last = read_json_file((dir / "track.json").string());
    } catch (const std::exception& e) {
      runner.fail(label, e.what(), row);
      return row;
    }
    ms.push_back(number_at(last, "tracking_ms_median"));
    cpu_ms.push_back(number_at(last, "tracking_cpu_ms_median"));
    fps.push_back(number_at(last, "tracking_fps_median"));
    with_mapping.push_back(number_at(last, "fps_including_mapping"));
    wall.push_back(run["wall_s"].get<double>());
  }
  if (ms.empty()) return row;
  row["run_dir"] = dir.string();
  row["tracking_ms_median"] = runtime::number_or_null(median_of(ms));
  row["tracking_cpu_ms_median"] = runtime::number_or_null(median_of(cpu_ms));
  row["tracking_fps_median"] = runtime::number_or_null(median_of(fps));
  row["fps_including_mapping"] = runtime::number_or_null(median_of(with_mapping));
  row["wall_s_median"] = runtime::number_or_null(median_of(wall));
  copy_numbers(last, std::vector<std::string>{"tracked_fraction_after_init", "keyframes", "map_points"}, row);
  try {
    add_ate(dir, log, row);  // the last repeat's trajectory (the tracker is deterministic)
  } catch (const std::exception& e) {
    runner.fail("track " + name + " " + s.name + " ATE", e.what(), row);
  }
  return row;
}

}  // namespace

Json run_track_section(Runner& runner) {
  Json rows = Json::array();
  for (const std::string& log : runner.options().logs) {
    if (runner.stopped()) return rows;
    // Warm-up (discarded): page cache and CPU clocks settle before the timed runs.
    Json warm;
    const fs::path dir = runner.run_dir("track", log_name(log), "warmup");
    runner.run_odgs("track " + log_name(log) + " warm-up (discarded)",
                    {"track", "--log", log, "--out", dir.string(), "--quiet", "--max-frames", "10"}, dir, false, warm);
    for (const TrackSetting& s : track_settings(runner.options().quick)) {
      if (runner.stopped()) return rows;
      rows.push_back(track_setting(runner, log, s));
    }
  }
  return rows;
}

}  // namespace odgs::bench
