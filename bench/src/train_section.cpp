// odgs bench, train section: `odgs train` at several wall-clock budgets for ODGS (ERP) and the
// cube-face 3DGS baseline, and ODGS at several Gaussian budgets; figures from metrics.json.
#include <cmath>
#include <filesystem>
#include <sstream>

#include "runner.h"

namespace fs = std::filesystem;

namespace odgs::bench {

namespace {

std::string trainer_name(const std::string& mode) { return mode == "erp" ? "ODGS (ERP)" : "3DGS cube faces (P6)"; }

std::string seconds_tag(double s) {
  std::ostringstream o;
  o << s << "s";
  return o.str();
}

Json train_once(Runner& runner, const std::string& log, const std::string& mode, double budget, long long cap) {
  const std::string name = log_name(log);
  Json row;
  row["log"] = name;
  row["trainer"] = trainer_name(mode);
  row["camera_model"] = mode;
  row["budget_s"] = budget;
  row["max_gaussians"] = cap;  // 0: the config's cap
  const std::string tag = mode + "_" + seconds_tag(budget) + (cap > 0 ? "_cap" + std::to_string(cap) : "");
  const fs::path dir = runner.run_dir("train", name, tag);
  std::ostringstream budget_text;
  budget_text << budget;  // "30", not std::to_string's "30.000000"
  std::vector<std::string> args = {"train", "--log", log, "--out", dir.string(), "--budget-seconds",
                                   budget_text.str(), "--camera-model", mode, "--no-images", "--quiet"};
  const fs::path init = fs::path(log) / "points3d.ply";
  const bool has_init = fs::exists(init);
  row["init"] = has_init ? init.string() : "none (the trainer's own initialisation)";
  if (has_init) args.insert(args.end(), {"--init", init.string()});
  if (cap > 0) args.insert(args.end(), {"--max-gaussians", std::to_string(cap)});
  const std::string label = "train " + name + " " + mode + " " + seconds_tag(budget) +
                            (cap > 0 ? " cap " + std::to_string(cap) : "");
  if (!runner.run_odgs(label, args, dir, true, row)) return row;
  try {
    const Json m = read_json_file((dir / "metrics.json").string());
    copy_numbers(m, std::vector<std::string>{"iterations", "seconds_per_iteration", "train_seconds", "num_gaussians",
                                             "psnr", "ssim", "ws_psnr", "persp_psnr", "persp_ssim"},
                 row);
    row["depth_median_rel_error"] = number_field(m, "depth.all.median_rel_error");
  } catch (const std::exception& e) {
    runner.fail(label, e.what(), row);
  }
  return row;
}

}  // namespace

Json run_train_section(Runner& runner) {
  const BenchOptions& o = runner.options();
  Json rows = Json::array();
  for (const std::string& log : o.logs) {
    for (double budget : o.budgets_s)
      for (const std::string& mode : o.train_modes) {
        if (runner.stopped()) return rows;
        Json row = train_once(runner, log, mode, budget, 0);
        row["series"] = "time_budget";
        rows.push_back(std::move(row));
      }
    for (long long cap : o.max_gaussians) {
      if (runner.stopped()) return rows;
      Json row = train_once(runner, log, "erp", o.caps_budget_s, cap);
      row["series"] = "gaussian_budget";
      rows.push_back(std::move(row));
    }
  }
  return rows;
}

}  // namespace odgs::bench
