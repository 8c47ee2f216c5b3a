#pragma once
// The one place that binds sections of the YAML configuration to the options structs, with
// one defaults policy for all of them:
//  * every key is optional: an absent key (or section) keeps the C++ struct default;
//  * an unknown key is an error naming the file, line and the allowed keys;
//  * a value of the wrong type or out of range is an error naming the file, line and key;
//  * each struct's check() runs in the binder, and its errors name the file.
// config/default.yaml writes the struct defaults down: a test binds it and an empty file and
// requires identical values, so the file documents the defaults and cannot drift from them.
// Top-level sections that no binder here reads are left alone (their owners bind them).
#include <array>
#include <cstdint>
#include <initializer_list>
#include <set>
#include <stdexcept>
#include <string>

#include "config.h"
#include "json.h"
#include "odgs/capture/error.h"
#include "odgs/capture/log_io.h"
#include "odgs/capture/v4l2_capture.h"
#include "odgs/slam/tracker.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/init.h"
#include "odgs/splat/rasterizer.h"
#include "odgs/splat/trainer.h"

namespace odgs::runtime {

// `train:` (and log.quat_order): what `odgs train` and the mapping node train with.
struct TrainConfig {
  splat::TrainerOptions trainer;
  splat::DatasetOptions dataset;  // quat_order from log.quat_order; trajectory only from the CLI
  splat::InitOptions init;        // max_sh_degree follows trainer.sh_degree
  long long iterations = 30000;   // run length without --iterations / --budget-seconds
  double budget_slowdown = 1.5;   // budget runs: mean s/it over the run / s/it of the first iterations
  int progress_every = 100;       // a progress line every N iterations
  int csv_every = 10;             // a train_log.csv row every N iterations
  int random_points = 20000;      // random init without points: this many ...
  float random_padding = 2.0f;    // ... in the cameras' box grown by this (metres)
  bool extent_from_points = true;  // raise the extent to the initial points' median distance
  // Floor bound of `odgs train` (train.floor): fit the floor plane to the initial point
  // cloud under the training cameras (slam::estimate_ground_plane) and keep the Gaussians
  // above it (TrainerOptions::floor_tolerance / floor_reach).
  bool fit_floor = false;  // off: -1.4 dB on oa-roam-A for a better floor (README "Floor bound in odgs train")
  std::string render_backend = "auto";  // splat::make_rasterizer(): auto | cpu | cuda | cuda-emulated
  void check() const;             // throws InputError naming the field
};

// One binder per section; each takes the root of a loaded file (load_config).
odgs::LogReadOptions bind_log(const ConfigSection& root);      // log:
TrainConfig bind_train(const ConfigSection& root);             // train: (+ log.quat_order)
slam::TrackerOptions bind_tracker(const ConfigSection& root);  // slam:
odgs::V4l2Options bind_capture(const ConfigSection& root);     // capture:
// load_config(path), then every section bound once so that a bad value anywhere in the file
// is an error naming its line, also in a section the command does not use (a typo in
// capture: is not ignored by `odgs train`). Commands load their configuration with it.
ConfigSection load_checked_config(const std::string& path);

// Every key of a section with the value bound, in the file's layout (nested sections as
// objects). Tests compare bindings with it; a report can record what a run used.
Json log_values(const odgs::LogReadOptions& options);
Json train_values(const TrainConfig& config);
Json tracker_values(const slam::TrackerOptions& options);
Json capture_values(const odgs::V4l2Options& options);

// --- The mechanism, for binders of further sections (mapper:, node:) -----------------------
// A section's keys are listed once, in a function template over a visitor:
//   template <class V, class O> void mapper_fields(V& v, O& o) {
//     v("iterations_per_keyframe", o.iterations_per_keyframe);
//     v.choice("mode", o.mode, parse_mode, {"fast", "full"});
//     v.section("densify", [&](auto& s) { s("interval", o.densify.interval); });
//   }
// ConfigReader binds the list (an absent key keeps the member's value; unknown keys are
// rejected by finish()); ConfigWriter records the values. So the allowed keys, the binding
// and the listing cannot disagree. A binder is then:
//   MapperOptions o;
//   ConfigReader r(root.optional_section("mapper"));
//   mapper_fields(r, o);
//   r.finish();
//   check_in_file(r.section(), o);

class ConfigReader {
 public:
  explicit ConfigReader(ConfigSection section) : section_(std::move(section)) {}
  void operator()(const char* key, bool& value);
  void operator()(const char* key, int& value);
  void operator()(const char* key, long long& value);
  void operator()(const char* key, std::uint64_t& value);  // also std::size_t; >= 0
  void operator()(const char* key, float& value);
  void operator()(const char* key, double& value);
  void operator()(const char* key, std::string& value);
  void operator()(const char* key, std::array<float, 3>& value);
  // An enum named in the file: `names` lists every name `parse` accepts (the error lists them).
  template <class E, class Parse>
  void choice(const char* key, E& value, Parse parse, std::initializer_list<const char*> names);
  template <class Body>
  void section(const char* key, Body&& body);
  // Throws InputError (file, line, allowed keys) for any key of the section no visit named.
  void finish() const;
  const ConfigSection& section() const { return section_; }

 private:
  float to_float(const char* key, double v) const;  // InputError beyond float's range
  bool take(const char* key);  // marks the key as allowed; true when the file sets it
  [[noreturn]] void bad_choice(const char* key, const std::string& got, std::initializer_list<const char*> names) const;
  ConfigSection section_;
  std::set<std::string> allowed_;
};

class ConfigWriter {
 public:
  template <class T>
  void operator()(const char* key, const T& value) {
    json_[key] = value;
  }
  void operator()(const char* key, float value);  // as its shortest decimal (0.2f is 0.2, not 0.200000003)
  void operator()(const char* key, const std::array<float, 3>& value);
  template <class E, class Parse>
  void choice(const char* key, const E& value, Parse parse, std::initializer_list<const char*> names);
  template <class Body>
  void section(const char* key, Body&& body);
  const Json& json() const { return json_; }

 private:
  Json json_ = Json::object();
};

// options.check(), its InputError re-thrown naming the file and, when the message names a key
// of `section` (or of its sub-sections), that key's line.
template <class Options>
void check_in_file(const ConfigSection& section, const Options& options) {
  try {
    options.check();
  } catch (const odgs::InputError& e) {
    throw odgs::InputError(section.file(), section.line_of_key_named_in(e.what()), e.what());
  } catch (const std::invalid_argument& e) {  // library option checks that predate InputError
    throw odgs::InputError(section.file(), section.line_of_key_named_in(e.what()), e.what());
  }
}

// --- template definitions --------------------------------------------------------------------

template <class E, class Parse>
void ConfigReader::choice(const char* key, E& value, Parse parse, std::initializer_list<const char*> names) {
  if (!take(key)) return;
  const std::string name = section_.get_string(key);
  for (const char* n : names) {
    if (name == n) {
      value = parse(name);
      return;
    }
  }
  bad_choice(key, name, names);
}

template <class Body>
void ConfigReader::section(const char* key, Body&& body) {
  take(key);
  ConfigReader sub(section_.optional_section(key));
  body(sub);
  sub.finish();
}

template <class E, class Parse>
void ConfigWriter::choice(const char* key, const E& value, Parse parse, std::initializer_list<const char*> names) {
  for (const char* n : names) {
    if (parse(n) == value) {
      json_[key] = n;
      return;
    }
  }
  throw std::logic_error(std::string("config key '") + key + "': the value has no name in the list");
}

template <class Body>
void ConfigWriter::section(const char* key, Body&& body) {
  ConfigWriter sub;
  body(sub);
  json_[key] = sub.json_;
}

}  // namespace odgs::runtime
