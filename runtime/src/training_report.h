#pragma once
// The report of a training run: OUT/metrics.json (machine-readable; tools/bench_*.sh and the
// tests read its top-level keys) and OUT/summary.txt (for people), from the held-out and
// perspective evaluations. `odgs train` and the mapping node write the same files.
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "json.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/depth_eval.h"
#include "odgs/splat/trainer.h"
#include "training_floor.h"

namespace odgs::runtime {

// What the report says besides the trainer's own state (iterations, Gaussians, timings).
struct MetricsReportInfo {
  std::string dataset;             // "dataset": the log directory or transforms.json path
  std::string kind;                // "kind": "360vo" | "transforms.json" | ...
  std::string camera_model;        // "camera_model": "erp" | "cubemap" | "pinhole"
  bool erp = true;                 // the source frames are ERP (the summary's labels)
  int width = 0, height = 0;       // "resolution" of the source frames
  std::optional<int> face_size;    // "face_size" of cubemap training (null otherwise)
  std::string init;                // "init": what the model started from
  double train_seconds = 0.0;      // wall-clock of the training steps
  double eval_seconds = 0.0;       // wall-clock of the evaluation (not in train_seconds)
  int downscale = 1;
  std::size_t num_test_views = 0;  // held-out frames
  std::size_t num_persp_views = 0;
  std::string map_path;            // the summary's "outputs" line
  bool images = true;              // test/ renders were written
  // "depth": the map's range error at the held-out frames (logs with depth/; null otherwise).
  std::optional<splat::DepthErrorReports> depth;
  // "floor": the floor bound's plane (train.floor.fit with a point-cloud init; null otherwise).
  std::optional<TrainingFloor> floor;
  // "range_samples": range samples attached to the training views (null when
  // train.loss.depth_weight is 0).
  std::size_t range_samples = 0;
  // "exposure"."held_out_gains": the held-out frames' gains fitted for the evaluation
  // (train.exposure.optimise; empty otherwise), by frame name.
  std::vector<std::pair<std::string, splat::Exposure>> held_out_exposures;
};

// The data-set fields of the report (dataset, kind, camera model, size, view counts).
MetricsReportInfo metrics_report_info(const splat::Dataset& ds, int downscale);

// What the trainer's densification rounds did, summed (metrics.json and the node's
// report.json "densify"): clones, splits (screen-large ones), exchanges at the budget,
// prunes, candidates left out, and the screen-size rule's error gate.
Json densify_json(const splat::Trainer& trainer);

// The views' exposures (metrics.json and the node's report.json "exposure"): whether they are
// optimised, how many were fitted against the map, the range of their gains (all channels),
// the mean fit (the frames' mean gain over the map's colours: the gauge makes it 1 as the
// views are refitted), each view's gain, how held-out frames got theirs (`held_out`) and,
// given, their gains by frame name.
Json exposure_json(const splat::Trainer& trainer, bool optimised, const std::string& held_out,
                   const std::vector<std::pair<std::string, splat::Exposure>>* held_out_gains = nullptr);

// Writes OUT/metrics.json and OUT/summary.txt (atomically); returns the summary text.
std::string write_metrics_report(const std::string& out_dir, const splat::Trainer& trainer,
                                 const MetricsReportInfo& info, const splat::EvalResult& test,
                                 const splat::EvalResult& persp);

}  // namespace odgs::runtime
