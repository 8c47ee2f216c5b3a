// odgs synth: renders the procedural scene into a 360VO-style log.
#include <chrono>
#include <cstdio>
#include <iostream>

#include "command.h"
#include "odgs/capture/error.h"
#include "odgs/synth/synth.h"

namespace {

// An integer option that must fit an int (range checks beyond that are SynthOptions::check()).
int int_option(odgs::runtime::Args& a, const std::string& name, int fallback) {
  const long long v = a.get_int(name, fallback);
  if (v < -1000000000LL || v > 1000000000LL)
    throw odgs::InputError("odgs synth: --" + name + " value " + std::to_string(v) + " is out of range");
  return static_cast<int>(v);
}

std::uint64_t seed_option(odgs::runtime::Args& a) {
  const long long seed = a.get_int("seed", 0);
  if (seed < 0) throw odgs::InputError("odgs synth: --seed must be >= 0, got " + std::to_string(seed));
  return static_cast<std::uint64_t>(seed);
}

// --scene spheres: the pinhole ring of the peer comparison, as a transforms.json data set.
int run_ring(odgs::runtime::Args& a, const std::string& out) {
  odgs::synth::RingSceneOptions o;
  o.width = int_option(a, "width", o.width);
  o.height = int_option(a, "height", o.height);
  o.cameras = int_option(a, "frames", o.cameras);
  o.points = int_option(a, "points", o.points);
  o.samples_per_axis = int_option(a, "samples", o.samples_per_axis);
  o.threads = int_option(a, "threads", o.threads);
  o.seed = seed_option(a);
  const bool quiet = a.flag("quiet");
  a.finish();
  o.check();
  const auto t0 = std::chrono::steady_clock::now();
  odgs::synth::write_ring_scene(out, o, [&](int done, int total) {
    if (!quiet) std::fprintf(stderr, "synth: camera %d/%d\n", done, total);
  });
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("synth: wrote %d pinhole images (%dx%d, spheres ring, seed %llu), transforms.json and %d points to %s in %.2f s\n",
              o.cameras, o.width, o.height, static_cast<unsigned long long>(o.seed), o.points, out.c_str(), secs);
  return 0;
}

// --reexpose LOG: an existing log as a camera with auto exposure would have filmed it.
int run_reexpose(odgs::runtime::Args& a, const std::string& in, const std::string& out) {
  const double amplitude = a.get_double("exposure", 0.25);
  const int period = int_option(a, "exposure-period", 40);
  const bool quiet = a.flag("quiet");
  a.finish();
  odgs::synth::reexpose_log(in, out, amplitude, period, [&](int done, int total) {
    if (!quiet && (done % 50 == 0 || done == total)) std::fprintf(stderr, "synth: image %d/%d\n", done, total);
  });
  std::printf("synth: wrote %s re-exposed (gain exp(%g sin(2 pi k / %d + 0.6 c)) per channel c, exposure.txt) to %s\n",
              in.c_str(), amplitude, period, out.c_str());
  return 0;
}

int run_synth(odgs::runtime::Args& a) {
  odgs::synth::SynthOptions o;
  const std::string out = a.require("out");
  if (a.has("reexpose")) return run_reexpose(a, a.require("reexpose"), out);
  if (a.get("scene", "") == "spheres") return run_ring(a, out);
  o.width = int_option(a, "width", o.width);
  o.num_frames = int_option(a, "frames", o.num_frames);
  o.fps = a.get_double("fps", o.fps);
  o.scene = a.get("scene", o.scene);
  o.trajectory = a.get("trajectory", o.trajectory);
  o.seed = seed_option(a);
  o.threads = int_option(a, "threads", o.threads);
  o.samples_per_axis = int_option(a, "samples", o.samples_per_axis);
  o.depth = !a.flag("no-depth");
  o.persp_every = int_option(a, "persp-every", o.persp_every);
  o.persp_size = int_option(a, "persp-size", o.persp_size);
  o.sparse_points = int_option(a, "points", o.sparse_points);
  const bool quiet = a.flag("quiet");
  a.finish();
  o.check();

  const auto t0 = std::chrono::steady_clock::now();
  odgs::synth::write_synth_log(out, o, {}, [&](int done, int total) {
    if (!quiet) std::fprintf(stderr, "synth: frame %d/%d\n", done, total);
  });
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const int views = o.persp_every > 0 ? 4 * ((o.num_frames + o.persp_every - 1) / o.persp_every) : 0;
  std::printf("synth: wrote %d frames (%dx%d, %s, %s, seed %llu)%s and %d perspective views to %s in %.2f s\n",
              o.num_frames, o.width, o.width / 2, o.scene.c_str(), o.trajectory.c_str(),
              static_cast<unsigned long long>(o.seed), o.depth ? " with depth" : "", views, out.c_str(), secs);
  return 0;
}

}  // namespace

ODGS_COMMAND(odgs::runtime::Command{
    "synth", "render the procedural test scene into a 360VO-style log (ERP, depth, GT poses, views)",
    "usage: odgs synth --out DIR [options]\n"
    "  --out DIR             output log directory (new or without images/)\n"
    "  --width N             ERP width, height = N/2 (even, default 512)\n"
    "  --frames N            number of frames (default 60)\n"
    "  --fps F               frame rate for timestamps k/F (default 10)\n"
    "  --scene S             room | corridor (default room); spheres = the peer-comparison scene: a pinhole\n"
    "                        ring (--frames cameras, --width x --height, default 40 x 640x480, --points 20000)\n"
    "                        written as transforms.json + images/ + points.ply instead of a log\n"
    "  --height N            image height, spheres scene only (default 480)\n"
    "  --trajectory T        roam | ego | rotation (default roam)\n"
    "  --seed N              scene and trajectory seed (default 0)\n"
    "  --threads N           render threads, 0 = all cores (default 0; output does not depend on it)\n"
    "  --samples N           supersampling, N^2 rays per pixel (default 2)\n"
    "  --no-depth            do not write depth/\n"
    "  --persp-every N       perspective front/right/back/left views every N frames, 0 = none (default 10)\n"
    "  --persp-size N        size of the square 90-degree views (default 128)\n"
    "  --points N            points3d.ply: N training-frame pixels back-projected with +-1 cm noise,\n"
    "                        standing in for an SfM cloud (default 10000, 0 = none)\n"
    "  --quiet               no per-frame progress\n"
    "  --reexpose LOG        instead: copy the 360VO log LOG to --out with every frame's image and its\n"
    "                        perspective views multiplied per channel c by exp(A sin(2 pi k / P + 0.6 c))\n"
    "                        (frame id k; a camera's auto exposure and white balance), exposure.txt the gains\n"
    "  --exposure A          ... amplitude (default 0.25: gains 0.78-1.28)\n"
    "  --exposure-period P   ... period in frames (default 40)\n"
    "Writes images/NNNNNN.png, depth/NNNNNN.png (16-bit mm ray range), gt.txt (T_wc), persp/, points3d.ply, synth.json.",
    run_synth});
