// `odgs export`: a smaller copy of a Gaussian map for shipping to a robot or a viewer
// (fewer spherical-harmonics bands), still in the INRIA 3DGS layout every viewer reads.
#include <cstdio>
#include <filesystem>

#include "command.h"
#include "json.h"
#include "odgs/capture/error.h"
#include "odgs/splat/ply.h"

namespace {

namespace fs = std::filesystem;

int run_export(odgs::runtime::Args& a) {
  const std::string in = a.require("map");
  const std::string out = a.require("out");
  const int degree = static_cast<int>(a.get_int("sh-degree", 0, 0, odgs::splat::kMaxShDegree));
  const std::string json_path = a.get("json", "");
  a.finish();
  if (fs::exists(out) && fs::equivalent(in, out))
    throw odgs::InputError(out, 0, "--out is the input map: write the export to another file");
  odgs::splat::GaussianModel model = odgs::splat::load_gaussian_ply(in);
  const int degree_in = model.max_sh_degree;
  const std::uintmax_t bytes_in = fs::file_size(in);
  odgs::splat::reduce_sh_degree(model, degree);
  odgs::splat::save_gaussian_ply(out, model);
  const std::uintmax_t bytes_out = fs::file_size(out);
  std::printf("odgs export: %s: %zu Gaussians, SH degree %d, %.2f MB (%zu B/Gaussian) -> %s: SH degree %d, %.2f MB "
              "(%zu B/Gaussian), %.1f%% of the size\n",
              in.c_str(), model.size(), degree_in, bytes_in / 1e6, odgs::splat::gaussian_ply_row_bytes(degree_in),
              out.c_str(), model.max_sh_degree, bytes_out / 1e6, odgs::splat::gaussian_ply_row_bytes(model.max_sh_degree),
              bytes_in > 0 ? 100.0 * bytes_out / bytes_in : 0.0);
  if (!json_path.empty()) {
    odgs::runtime::write_json_atomic(
        json_path, odgs::runtime::Json{{"input", in},
                                       {"output", out},
                                       {"gaussians", model.size()},
                                       {"sh_degree_in", degree_in},
                                       {"sh_degree_out", model.max_sh_degree},
                                       {"bytes_in", bytes_in},
                                       {"bytes_out", bytes_out},
                                       {"bytes_per_gaussian_in", odgs::splat::gaussian_ply_row_bytes(degree_in)},
                                       {"bytes_per_gaussian_out", odgs::splat::gaussian_ply_row_bytes(model.max_sh_degree)}});
  }
  return 0;
}

}  // namespace

ODGS_COMMAND(odgs::runtime::Command{
    "export", "a smaller copy of a Gaussian map (fewer SH bands), INRIA layout",
    "odgs export --map M.ply --out SMALL.ply [--sh-degree D=0] [--json REPORT.json]\n"
    "  --sh-degree  spherical-harmonics bands kept (0: base colour only, 68 B per Gaussian instead of 248\n"
    "               at degree 3; 1: 104 B; 2: 164 B). A map whose degree is already at most D is copied.\n"
    "  --json       sizes before and after, machine-readable\n"
    "The PSNR this costs on a log: `odgs train --eval-only --init SMALL.ply --log DIR --out EVAL` against\n"
    "the same with M.ply (README \"Compact maps\").",
    [](odgs::runtime::Args& a) -> int { return run_export(a); }});
