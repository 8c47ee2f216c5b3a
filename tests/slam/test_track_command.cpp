// Contract of `odgs track` / `odgs eval ate`, run as the real binary on a tiny synth log.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

#include "odgs/capture/log_io.h"
#include "odgs/capture/trajectory_io.h"
#include "odgs/synth/synth.h"

namespace {

namespace fs = std::filesystem;

// build-x/tests/test_slam -> build-x/odgs
std::string odgs_binary() {
  const fs::path exe = fs::read_symlink("/proc/self/exe");
  return (exe.parent_path().parent_path() / "odgs").string();
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(TrackCommand, WritesTrajectoryPointsAndReport) {
  const std::string odgs = odgs_binary();
  if (!fs::exists(odgs)) GTEST_SKIP() << odgs << " is not built (ninja odgs)";
  const fs::path dir = fs::path(::testing::TempDir()) / ("odgs_track_cmd_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  odgs::synth::SynthOptions o;
  o.width = 256;
  o.num_frames = 15;
  o.samples_per_axis = 1;
  o.depth = false;
  o.persp_every = 0;
  o.threads = 2;
  odgs::synth::write_synth_log((dir / "log").string(), o);
  const std::string out = (dir / "out").string();
  const std::string cmd = odgs + " track --log " + (dir / "log").string() + " --out " + out +
                          " --features 800 --quiet > " + (dir / "stdout.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << slurp((dir / "stdout.txt").string());

  const auto traj = odgs::read_tum(out + "/trajectory.tum");
  const std::string report = slurp(out + "/track.json");
  std::size_t posed = 0;
  for (std::size_t p = report.find("\"has_pose\": true"); p != std::string::npos;
       p = report.find("\"has_pose\": true", p + 1))
    ++posed;
  EXPECT_EQ(traj.size(), posed);  // one row per frame that got a pose
  EXPECT_GE(traj.size(), 13u);
  const odgs::Log360 log = odgs::read_log((dir / "log").string());
  for (const auto& p : traj) {
    bool found = false;
    for (const auto& f : log.frames) found |= std::abs(f.timestamp - p.timestamp) < 1e-6;
    EXPECT_TRUE(found) << "timestamp " << p.timestamp << " is not an input frame's";
  }
  EXPECT_NE(report.find("\"tracked_fraction_after_init\""), std::string::npos);
  const std::string ply = slurp(out + "/points3d.ply");
  EXPECT_EQ(ply.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  EXPECT_NE(ply.find("property uchar red"), std::string::npos);

  const std::string eval = odgs + " eval ate --est " + out + "/trajectory.tum --gt " + (dir / "log" / "gt.txt").string() +
                           " --json " + (dir / "ate.json").string() + " > " + (dir / "eval.txt").string() + " 2>&1";
  ASSERT_EQ(std::system(eval.c_str()), 0) << slurp((dir / "eval.txt").string());
  const std::string ate = slurp((dir / "ate.json").string());
  EXPECT_NE(ate.find("\"ate_rmse_percent_of_path\""), std::string::npos);
  // A bad option is an error, not ignored.
  EXPECT_EQ(WEXITSTATUS(std::system((odgs + " eval ate --est x --gt y --bogus 1 > /dev/null 2>&1").c_str())), 1);
  fs::remove_all(dir);
}

}  // namespace
