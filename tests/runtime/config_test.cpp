#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <set>

#include "input_error_message.h"
#include "config.h"
#include "config_bind.h"
#include "config_bind_node.h"
#include "json.h"
#include "odgs/capture/error.h"

using odgs::test::input_error_message;
using odgs::InputError;
using namespace odgs::runtime;
using ::testing::HasSubstr;

namespace {

std::string write_yaml(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "odgs_config_test";
  std::filesystem::create_directories(dir);
  const auto p = (dir / name).string();
  std::ofstream(p) << text;
  return p;
}

}  // namespace

TEST(Config, TypedLookupsAndErrorsNameFileAndKey) {
  const auto path = write_yaml("a.yaml", "train:\n  iterations: 100\n  lr: 0.5\n  name: x\n  flag: true\n");
  const ConfigSection root = load_config(path);
  const ConfigSection train = root.section("train");
  EXPECT_EQ(train.get_int("iterations"), 100);
  EXPECT_DOUBLE_EQ(train.get_double("lr"), 0.5);
  EXPECT_TRUE(train.get_bool("flag"));
  EXPECT_EQ(train.get_int("absent", 7), 7);
  const std::string missing = input_error_message([&] { train.get_double("absent"); });
  EXPECT_THAT(missing, HasSubstr(path));
  EXPECT_THAT(missing, HasSubstr("'train.absent' is missing"));
  const std::string wrong = input_error_message([&] { train.get_int("name"); });
  EXPECT_THAT(wrong, HasSubstr("'train.name' must be an integer"));
  EXPECT_THAT(wrong, HasSubstr(":4:"));
}

TEST(Config, UnknownKeysAndSyntaxErrorsAreReported) {
  const auto path = write_yaml("b.yaml", "train:\n  iterations: 1\n  typo_key: 2\n");
  const ConfigSection train = load_config(path).section("train");
  const std::string unknown = input_error_message([&] { train.check_keys({"iterations"}); });
  EXPECT_THAT(unknown, HasSubstr("unknown key 'train.typo_key'"));
  EXPECT_THAT(unknown, HasSubstr(":3:"));

  const auto bad = write_yaml("c.yaml", "train: [1, 2\n");
  EXPECT_THAT(input_error_message([&] { load_config(bad); }), HasSubstr("YAML syntax error"));
  EXPECT_THAT(input_error_message([&] { load_config("/nonexistent/x.yaml"); }), HasSubstr("configuration file is missing"));
}

// Issue 11: a typo'd section, a key given twice and a NaN option used to be accepted or
// to end in "internal error" with no file named.
TEST(Config, UnknownSectionsDuplicateKeysAndBadValuesNameFileAndLine) {
  const auto sec = write_yaml("d.yaml", "train:\n  iterations: 1\ntrian:\n  iterations: 2\n");
  const std::string unknown = input_error_message([&] { load_config(sec); });
  EXPECT_THAT(unknown, HasSubstr("unknown key 'trian'"));
  EXPECT_THAT(unknown, HasSubstr(":3:"));
  const auto dup = write_yaml("e.yaml", "train:\n  render:\n    near: 0.2\n    near: 0.3\n");
  const std::string twice = input_error_message([&] { load_config(dup); });
  EXPECT_THAT(twice, HasSubstr("duplicate key 'train.render.near' (first given at line 3)"));
  EXPECT_THAT(twice, HasSubstr(":4:"));
  const auto dup_top = write_yaml("f.yaml", "slam:\n  ransac_px: 2\nslam:\n  ransac_px: 3\n");
  EXPECT_THAT(input_error_message([&] { load_config(dup_top); }), HasSubstr("duplicate key 'slam'"));
  const auto nan = write_yaml("g.yaml", "train:\n  render:\n    near: .nan\n");
  const std::string bad = input_error_message([&] { bind_train(load_config(nan)); });
  EXPECT_THAT(bad, HasSubstr(nan));
  EXPECT_THAT(bad, HasSubstr("near must be finite"));
  const auto knn = write_yaml("h.yaml", "train:\n  init:\n    knn: 100000000\n");
  EXPECT_THAT(input_error_message([&] { bind_train(load_config(knn)); }), HasSubstr("knn must be in 1..64"));
}

TEST(Config, BundledDefaultLoads) {
  const ConfigSection root = load_config(default_config_path());
  EXPECT_TRUE(root.has("log"));
  EXPECT_EQ(root.section("log").get_string("quat_order"), "xyzw");
}

// --- Binding sections to the options structs (config_bind.h) ---------------------------------

namespace {

// Dotted paths of every key under a YAML mapping ("lr.mean", ...).
void yaml_keys(const YAML::Node& n, const std::string& prefix, std::set<std::string>* out) {
  for (const auto& kv : n) {
    const std::string key = prefix + kv.first.as<std::string>();
    if (kv.second.IsMap())
      yaml_keys(kv.second, key + ".", out);
    else
      out->insert(key);
  }
}

void json_keys(const Json& j, const std::string& prefix, std::set<std::string>* out) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it->is_object())
      json_keys(*it, prefix + it.key() + ".", out);
    else
      out->insert(prefix + it.key());
  }
}

// Every bound value of the sections config_bind.h knows, keyed by section.
Json all_values(const ConfigSection& root) {
  Json j;
  j["log"] = log_values(bind_log(root));
  j["train"] = train_values(bind_train(root));
  j["slam"] = tracker_values(bind_tracker(root));
  j["capture"] = capture_values(bind_capture(root));
  j["mapper"] = mapper_values(bind_mapper(root));
  j["node"] = node_values(bind_node(root));
  return j;
}

}  // namespace

// default.yaml documents the struct defaults: binding it changes nothing, and it lists every
// key the binders know (so a new option cannot go undocumented, nor a documented value drift).
TEST(ConfigBind, DefaultYamlEqualsStructDefaults) {
  const ConfigSection defaults = load_config(default_config_path());
  const ConfigSection empty = load_config(write_yaml("empty.yaml", ""));
  const Json from_file = all_values(defaults), from_structs = all_values(empty);
  for (const char* section : {"log", "train", "slam", "capture", "mapper", "node"}) {
    const Json& a = from_file[section];
    const Json& b = from_structs[section];
    for (auto it = b.begin(); it != b.end(); ++it)
      EXPECT_EQ(a[it.key()], *it) << section << "." << it.key() << ": default.yaml differs from the struct default";
    EXPECT_EQ(a, b) << section;
    std::set<std::string> documented, bound;
    yaml_keys(defaults.node()[section], "", &documented);
    json_keys(b, "", &bound);
    EXPECT_EQ(documented, bound) << section << ": default.yaml and the binder list different keys";
  }
}

TEST(ConfigBind, AbsentOrEmptySectionsKeepDefaultsForeignSectionsAreRefused) {
  const auto path = write_yaml("absent.yaml", "train:\nslam:\n");
  const ConfigSection root = load_config(path);
  const ConfigSection empty = load_config(write_yaml("empty2.yaml", "# nothing\n"));
  EXPECT_EQ(all_values(root), all_values(empty));
  // A section no odgs command reads is a typo as far as the file can tell (issue 11).
  const auto foreign = write_yaml("foreign.yaml", "train:\nother_tool:\n  anything: 1\n");
  EXPECT_THAT(input_error_message([&] { load_config(foreign); }), HasSubstr("unknown key 'other_tool'"));
  EXPECT_THAT(input_error_message([] { load_config(write_yaml("list.yaml", "- 1\n- 2\n")); }), HasSubstr("mapping of sections"));
  // Found by fuzzing: a list or mapping as a key ended in yaml-cpp's "bad conversion".
  EXPECT_THAT(input_error_message([] { load_config(write_yaml("listkey.yaml", "train:\n  ? [a, b]\n  : 1\n")); }),
              HasSubstr("listkey.yaml:2: a key under 'train' must be a name, not a list or mapping"));
  EXPECT_THAT(input_error_message([] { load_config(write_yaml("mapkey.yaml", "? {x: 1}\n: 2\n")); }),
              HasSubstr("a key must be a name"));
}

TEST(ConfigBind, UnknownKeyNamesFileLineAndAllowedKeys) {
  const auto path = write_yaml("unknown.yaml", "train:\n  lr:\n    mean: 1.0e-4\n    meen_final: 2\n");
  const std::string e = input_error_message([&] { bind_train(load_config(path)); });
  EXPECT_THAT(e, HasSubstr(path + ":4:"));
  EXPECT_THAT(e, HasSubstr("unknown key 'train.lr.meen_final'"));
  EXPECT_THAT(e, HasSubstr("allowed: adam_beta1, adam_beta2, adam_eps, log_scale, mean, mean_delay_mult"));
  const auto capture = write_yaml("unknown_capture.yaml", "capture:\n  devise: /dev/video2\n");
  EXPECT_THAT(input_error_message([&] { bind_capture(load_config(capture)); }), HasSubstr("unknown key 'capture.devise'"));
  const auto slam = write_yaml("unknown_slam.yaml", "slam:\n  features:\n    max_feature: 10\n");
  EXPECT_THAT(input_error_message([&] { bind_tracker(load_config(slam)); }), HasSubstr("unknown key 'slam.features.max_feature'"));
}

TEST(ConfigBind, WrongTypesAndValuesNameFileAndLine) {
  auto expect = [](const std::string& name, const std::string& text, const std::function<void(const ConfigSection&)>& bind,
                   const std::string& where, const std::string& what) {
    const auto path = write_yaml(name, text);
    const std::string e = input_error_message([&] { bind(load_config(path)); });
    EXPECT_THAT(e, HasSubstr(path + where)) << text;
    EXPECT_THAT(e, HasSubstr(what)) << text;
  };
  const auto train = [](const ConfigSection& r) { bind_train(r); };
  expect("t1.yaml", "slam:\n  min_features: 1\n  features:\n    max_features: many\n",
         [](const ConfigSection& r) { bind_tracker(r); }, ":4:", "'slam.features.max_features' must be an integer");
  expect("t2.yaml", "train:\n  extent_from_points: maybe\n", train, ":2:", "'train.extent_from_points' must be true or false");
  expect("t3.yaml", "train:\n  camera_model: fisheye\n", train, ":2:",
         "'train.camera_model' must be one of: erp, cubemap (got 'fisheye')");
  expect("t4.yaml", "train:\n  densify:\n    max_gaussians: -5\n", train, ":3:", "'train.densify.max_gaussians' must be >= 0");
  expect("t5.yaml", "train:\n  render:\n    background: [0, 1]\n", train, ":3:", "must be a list of 3 numbers");
  expect("t6.yaml", "train:\n  lr: 0.1\n", train, ":2:", "'train.lr' must be a mapping");
  expect("t7.yaml", "log:\n  quat_order: zyxw\n", [](const ConfigSection& r) { bind_log(r); }, ":2:",
         "must be one of: xyzw, wxyz");
  // check() runs in the binder; its errors name the file and the line of the key they name.
  expect("t8.yaml", "train:\n  sh_degree: 7\n", train, ":2: ", "sh_degree must be in 0..3");
  expect("t9.yaml", "log:\n  fps_without_gt: 0\n", [](const ConfigSection& r) { bind_log(r); }, ":2: ", "fps_without_gt");
  expect("t10.yaml", "capture:\n  device: /dev/video0\n  width: -1\n", [](const ConfigSection& r) { bind_capture(r); }, ":3: ",
         "width");
  expect("t11.yaml", "train:\n  iterations: 100\n  render:\n    backend: vulkan\n", train, ":4: ",
         "render.backend 'vulkan' is not one of: auto");
  // A key name the message shares with another section's key: the one under the section
  // the message names wins (densify.interval, not a top-level interval).
  expect("t12.yaml", "train:\n  densify:\n    start_iteration: 10\n    interval: 0\n", train, ":4: ", "interval must be >= 1");
  // The options' checks name the key as the YAML spells it, not the struct field.
  expect("t13.yaml", "train:\n  densify:\n    interval: 100\n    prune_min_opacity: 2\n", train, ":4: ",
         "train.densify.prune_min_opacity must be in [0, 1)");
  expect("t14.yaml", "train:\n  loss:\n    ssim_lambda: 2\n", train, ":3: ", "train.loss.ssim_lambda must be in [0, 1]");
  expect("t15.yaml", "train:\n  init:\n    knn: 3\n    opacity: 1.5\n", train, ":4: ", "train.init.opacity must be in (0, 1)");
  expect("t16.yaml", "train:\n  lr:\n    adam_beta1: 1.5\n", train, ":3: ", "train.lr.adam_beta1 must be in [0, 1)");
  expect("t17.yaml", "train:\n  lr:\n    mean_final: -1\n", train, ":3: ", "train.lr.mean_final must be >= 0");
  expect("t18.yaml", "train:\n  densify:\n    min_interval: 0\n", train, ":3: ", "train.densify.min_interval must be >= 1");
  // A number beyond float's range would become inf, which "> 0" checks let through.
  expect("t19.yaml", "train:\n  lr:\n    mean: 1e40\n", train, ":3:", "'train.lr.mean' is out of range (1e+40");
  expect("t20.yaml", "train:\n  render:\n    background: [0, -1e39, 0]\n", train, ":3:", "'train.render.background' is out of range");
}

// Commands load with load_checked_config: a bad value in a section the command does not
// bind itself (capture: for `odgs train`) is still an error, with its line.
TEST(ConfigBind, CheckedLoadRejectsBadValuesInEverySection) {
  for (const char* text : {"capture:\n  fps: -3\n", "mapper:\n  floor_tolerance: 2\n", "node:\n  refine_iterations: -1\n", "mapper:\n  mean_lr_factor: .inf\n", "node:\n  serve_nice: 20\n", "node:\n  serve_via_erp: 9\n",
                           "slam:\n  ba_window: 0\n", "log:\n  fps_without_gt: -1\n", "train:\n  sh_degree: 9\n"}) {
    const auto path = write_yaml("checked.yaml", text);
    EXPECT_NO_THROW(load_config(path)) << text;
    EXPECT_THAT(input_error_message([&] { load_checked_config(path); }), HasSubstr(path + ":2: ")) << text;
  }
  EXPECT_NO_THROW(load_checked_config(default_config_path()));
}

// Every configuration the project ships loads and passes its checks (config/refit_sh1.yaml:
// the refit of an `odgs export --sh-degree 1` map, README "Compact maps"; config/compact.yaml:
// the growth stop with perspective views through the ERP projection).
TEST(ConfigBind, ShippedConfigurationsLoad) {
  const std::filesystem::path dir = std::filesystem::path(default_config_path()).parent_path();
  EXPECT_NO_THROW(load_checked_config((dir / "refit_sh1.yaml").string()));
  const TrainConfig refit = bind_train(load_config((dir / "refit_sh1.yaml").string()));
  EXPECT_EQ(refit.trainer.sh_degree, 1);
  EXPECT_GT(refit.trainer.densify.start_iteration, 100000);
  EXPECT_NO_THROW(load_checked_config((dir / "compact.yaml").string()));
  const TrainConfig compact = bind_train(load_config((dir / "compact.yaml").string()));
  EXPECT_FLOAT_EQ(compact.trainer.densify.growth_stop_gain, 0.02f);
  EXPECT_FLOAT_EQ(compact.trainer.pinhole_via_erp, 2.0f);
  EXPECT_EQ(compact.trainer.densify.max_gaussians, 0u) << "no budget: the growth stop decides";
}

TEST(ConfigBind, TrainHonoursLogQuatOrder) {
  EXPECT_EQ(bind_train(load_config(write_yaml("q0.yaml", ""))).dataset.quat_order, odgs::QuatOrder::kXYZW);
  const ConfigSection root = load_config(write_yaml("q1.yaml", "log:\n  quat_order: wxyz\n"));
  EXPECT_EQ(bind_train(root).dataset.quat_order, odgs::QuatOrder::kWXYZ);
  EXPECT_EQ(bind_log(root).quat_order, odgs::QuatOrder::kWXYZ);
}

// A file that sets a few keys changes exactly those and keeps every other default.
TEST(ConfigBind, PartialTrainFile) {
  const auto path = write_yaml("partial.yaml",
                               "train:\n  iterations: 500\n  camera_model: cubemap\n  lr:\n    mean: 3.0e-4\n"
                               "  render:\n    background: [1, 1, 1]\n  densify:\n    interval: 50\n"
                               "    max_gaussians: 100000\n  seed: 7\n");
  const TrainConfig c = bind_train(load_config(path));
  EXPECT_EQ(c.iterations, 500);
  EXPECT_EQ(c.dataset.camera_mode, odgs::splat::CameraMode::kCubemap);
  EXPECT_FLOAT_EQ(c.trainer.lr.mean, 3.0e-4f);
  EXPECT_EQ(c.trainer.render.background, (std::array<float, 3>{1, 1, 1}));
  EXPECT_EQ(c.trainer.densify.interval, 50);
  EXPECT_EQ(c.trainer.densify.max_gaussians, 100000u);
  EXPECT_EQ(c.trainer.seed, 7u);
  EXPECT_EQ(c.init.max_sh_degree, c.trainer.sh_degree);

  const TrainConfig defaults;
  Json expected = train_values(defaults);
  expected["iterations"] = 500;
  expected["camera_model"] = "cubemap";
  expected["lr"]["mean"] = 3.0e-4;
  expected["render"]["background"] = {1.0, 1.0, 1.0};
  expected["densify"]["interval"] = 50;
  expected["densify"]["max_gaussians"] = 100000;
  expected["seed"] = 7;
  EXPECT_EQ(train_values(c), expected);
}

// Floats are listed as the decimals the file would hold, not as their binary expansion.
TEST(ConfigBind, ValuesListFloatsAsWritten) {
  const TrainConfig defaults;
  const Json v = train_values(defaults);
  EXPECT_EQ(json_text(v["loss"]["ssim_lambda"]), "0.2\n");
  EXPECT_EQ(v["lr"]["sh_rest"].get<double>(), 1.25e-4);
  EXPECT_EQ(v["render"]["eval_dilation"], "centre");
}
