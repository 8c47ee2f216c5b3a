// Views for navigation (view_render.h), render requests (render_request.h) and the HTTP
// render service (render_service.h): depth of a known wall, encodings, every refused
// request, served bytes equal to a direct render, and answers from one consistent snapshot.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <set>
#include <thread>

#include "map_publisher.h"
#include "odgs/capture/error.h"
#include "odgs/splat/dataset.h"
#include "odgs/splat/erp_view.h"
#include "odgs/splat/rasterizer.h"
#include "render_request.h"
#include "render_service.h"
#include "view_render.h"

// Last: <httplib.h> pulls in <resolv.h>, whose `_res` macro breaks Eigen headers after it.
#include <httplib.h>

namespace odgs::runtime {
namespace {

using ::testing::HasSubstr;

// Opaque wall of small Gaussians on the plane z = z0 (world = camera frame at identity),
// x, y in [-half, half], one colour. Blended depth sits a little in front of the wall on
// oblique rays (the first splat a ray meets takes most of the weight): about 2 % at 45 deg
// with sigma = spacing = 6 cm, so the depth test uses smaller, denser splats.
splat::GaussianModel wall(float z0, float half = 3.0f, float spacing = 0.06f, float r = 0.8f, float g = 0.4f,
                          float b = 0.2f, float sigma_of_spacing = 1.0f) {
  splat::GaussianModel m;
  const int n = static_cast<int>(std::round(2 * half / spacing)) + 1;
  m.resize(static_cast<std::size_t>(n) * n);
  m.active_sh_degree = 0;
  std::size_t i = 0;
  for (int iy = 0; iy < n; ++iy)
    for (int ix = 0; ix < n; ++ix, ++i) {
      m.mean[3 * i] = -half + ix * spacing, m.mean[3 * i + 1] = -half + iy * spacing, m.mean[3 * i + 2] = z0;
      for (int k = 0; k < 3; ++k) m.log_scale[3 * i + k] = std::log(spacing * sigma_of_spacing);
      m.log_scale[3 * i + 2] = std::log(0.002f);  // flat: a surface, not a slab
      m.quat[4 * i] = 1, m.quat[4 * i + 1] = m.quat[4 * i + 2] = m.quat[4 * i + 3] = 0;
      m.opacity[i] = splat::inverse_sigmoid(0.99f);
      m.set_rgb(i, r, g, b);
    }
  return m;
}

ViewImages render(const splat::GaussianModel& m, const CameraModel& cam, const ViewRenderOptions& o) {
  auto raster = splat::make_rasterizer("cpu");
  return render_view(*raster, m, cam, Pose(), o);
}

TEST(ViewRender, PinholeRangeAndZDepthOfAWall) {
  const splat::GaussianModel m = wall(2.0f, 2.0f, 0.03f, 0.8f, 0.4f, 0.2f, 0.5f);
  const Pinhole cam(40, 40, 32, 24, 64, 48);  // +-38.7 deg across, the wall fills it
  ViewRenderOptions o;
  o.depth = true;
  o.depth_kind = DepthKind::kZ;
  const ViewImages z = render(m, cam, o);
  o.depth_kind = DepthKind::kRange;
  const ViewImages r = render(m, cam, o);
  ASSERT_EQ(z.depth.size(), cv::Size(64, 48));
  for (int y = 0; y < 48; y += 5)
    for (int x = 0; x < 64; x += 7) {
      ASSERT_GT(r.alpha.at<float>(y, x), 0.9f) << x << "," << y;
      const double cos_ray = cam.unproject({x + 0.5, y + 0.5}).z();
      // 1.5 %: at 45 deg a pixel spans 10 cm of the wall, and the 0.3 px^2 screen-space
      // dilation widens the 1.5 cm splats to that, so the front ones weigh more (measured
      // 1.0 % there, < 0.1 % on axis).
      EXPECT_NEAR(z.depth.at<float>(y, x), 2.0, 0.03) << x << "," << y;
      EXPECT_NEAR(r.depth.at<float>(y, x), 2.0 / cos_ray, 0.015 * 2.0 / cos_ray) << x << "," << y;
    }
  EXPECT_NEAR(z.depth.at<float>(24, 32), 2.0, 0.004);  // on axis
  // Over every pixel, against the ray-cast range 2 / cos(ray angle): the median error
  // (measured 0.84 %, all of it in front of the wall: the alpha-weighted mean depth favours
  // the first splats an oblique ray meets).
  std::vector<double> rel;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      const double truth = 2.0 / cam.unproject({x + 0.5, y + 0.5}).z();
      rel.push_back(std::abs(r.depth.at<float>(y, x) - truth) / truth);
    }
  std::nth_element(rel.begin(), rel.begin() + rel.size() / 2, rel.end());
  const double median = rel[rel.size() / 2];
  std::printf("[ depth    ] wall at 2 m, 64x48 pinhole: median range error %.3f %%\n", 100 * median);
  EXPECT_LT(median, 0.012);
  // The corner ray is 45 deg off axis: range and z differ by sqrt(2) there, so the two kinds
  // are not the same image relabelled.
  EXPECT_GT(r.depth.at<float>(0, 0) / z.depth.at<float>(0, 0), 1.35f);
  const cv::Vec3b c = r.bgr.at<cv::Vec3b>(24, 32);
  EXPECT_NEAR(c[2], 0.8 * 255, 3);  // BGR order
  EXPECT_NEAR(c[0], 0.2 * 255, 3);
}

TEST(ViewRender, NoDepthWhereTheMapIsEmptyAndZRefusedForErp) {
  const splat::GaussianModel m = wall(2.0f, 1.0f);
  const Equirectangular erp(64, 32);
  ViewRenderOptions o;
  o.depth = true;
  const ViewImages v = render(m, erp, o);
  EXPECT_EQ(v.depth.at<float>(16, 48), 0.0f);  // 90 deg to the side of the wall: nothing there
  EXPECT_GT(v.depth.at<float>(16, 32), 1.9f);   // forward (+z): the wall
  EXPECT_LT(v.depth.at<float>(16, 32), 2.1f);
  o.depth_kind = DepthKind::kZ;
  EXPECT_THROW(render(m, erp, o), InputError);
  o.min_alpha = 0.0f;
  EXPECT_THROW(o.check(), InputError);
}

TEST(ViewRender, DepthEncodings) {
  cv::Mat d(1, 6, CV_32FC1);
  d.at<float>(0) = 0.0f;
  d.at<float>(1) = std::nanf("");
  d.at<float>(2) = 1.2345f;
  d.at<float>(3) = 70.0f;    // beyond 65.535 m
  d.at<float>(4) = -1.0f;
  d.at<float>(5) = 0.0004f;  // rounds to 0 mm: no depth
  const cv::Mat mm = depth_to_mm16(d);
  ASSERT_EQ(mm.type(), CV_16UC1);
  EXPECT_EQ(mm.at<std::uint16_t>(0), 0);
  EXPECT_EQ(mm.at<std::uint16_t>(1), 0);
  EXPECT_EQ(mm.at<std::uint16_t>(2), 1235);  // rounded, not truncated
  EXPECT_EQ(mm.at<std::uint16_t>(3), 65535);
  EXPECT_EQ(mm.at<std::uint16_t>(4), 0);
  EXPECT_EQ(mm.at<std::uint16_t>(5), 0);
  const std::string png = encode_png(mm);
  const cv::Mat back = cv::imdecode(std::vector<uchar>(png.begin(), png.end()), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(back.type(), CV_16UC1);
  EXPECT_EQ(back.at<std::uint16_t>(2), 1235);
  const std::string raw = float_image_bytes(d);
  ASSERT_EQ(raw.size(), 6 * sizeof(float));
  float f;
  std::memcpy(&f, raw.data() + 2 * sizeof(float), sizeof f);
  EXPECT_EQ(f, 1.2345f);
}

// A map fitted at coarser pixels than the view renders with the filter of those pixels
// (matched_dilation against GaussianModel::fitted_pixels_per_radian), as the trainer
// evaluates it; a map that does not say renders with 0.3 px^2 of the view.
TEST(ViewRender, MatchesTheFilterToThePixelsTheMapWasFittedAt) {
  // Sparse specks (1 cm splats 10 cm apart): the filter decides how much of the view they cover.
  splat::GaussianModel m = wall(2.0f, 2.0f, 0.1f, 0.8f, 0.4f, 0.2f, 0.1f);
  const Pinhole cam(40, 40, 32, 24, 64, 48);
  auto raster = splat::make_rasterizer("cpu");
  auto forward_bgr = [&](const CameraModel& c, float dilation) {
    splat::RenderOptions ro;
    ro.render_depth = false;
    ro.dilation = dilation;
    splat::RenderOutput out;
    raster->forward(m, c, Pose(), ro, &out);
    return splat::rgb_to_bgr8(out.rgb.data(), out.width, out.height);
  };
  ViewRenderOptions o;
  const ViewImages unknown = render(m, cam, o);
  EXPECT_EQ(cv::norm(unknown.bgr, forward_bgr(cam, 0.3f), cv::NORM_INF), 0.0);
  m.fitted_pixels_per_radian = 20.0;  // half the view's 40 px per radian: (2 x)^2 x 0.3 px^2
  const ViewImages fitted = render(m, cam, o);
  EXPECT_EQ(cv::norm(fitted.bgr, forward_bgr(cam, 1.2f), cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(fitted.bgr, unknown.bgr, cv::NORM_INF), 0.0);
  // An ERP view coarser than the fitted pixels keeps 0.3 px^2.
  const Equirectangular coarse(64, 32);  // 10.2 px per radian
  EXPECT_EQ(cv::norm(render(m, coarse, o).bgr, forward_bgr(coarse, 0.3f), cv::NORM_INF), 0.0);
  // Via ERP: the ERP it goes through (2 x 40 px per radian, height rounded up) gets the filter.
  o.via_erp = 2.0f;
  const Equirectangular erp = splat::via_erp_camera(cam, 2.0);
  splat::RenderOptions ro;
  ro.render_depth = false;
  ro.dilation = splat::matched_dilation(20.0, erp);
  EXPECT_NEAR(ro.dilation, 0.3f * 16, 0.05f);
  splat::RenderOutput erp_out;
  raster->forward(m, erp, Pose(), ro, &erp_out);
  const splat::RenderOutput resampled = splat::erp_render_to_pinhole(erp_out, cam);
  EXPECT_EQ(cv::norm(render(m, cam, o).bgr, splat::rgb_to_bgr8(resampled.rgb.data(), 64, 48), cv::NORM_INF), 0.0);
}

// A pinhole view via ERP is the ERP render at the view's pose with the view's filter,
// resampled (splat/erp_view.h), and keeps the wall's geometry: range and z as direct.
TEST(ViewRender, ViaErpIsTheErpRenderResampledWithTheViewsFilter) {
  const splat::GaussianModel m = wall(2.0f, 2.0f, 0.03f, 0.8f, 0.4f, 0.2f, 0.5f);
  const Pinhole cam(40, 40, 32, 24, 64, 48);
  const Pose T(Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitY())), Eigen::Vector3d(0.1, -0.05, 0.2));
  ViewRenderOptions o;
  o.depth = true;
  o.via_erp = 2.0f;
  auto raster = splat::make_rasterizer("cpu");
  const ViewImages via = render_view(*raster, m, cam, T, o);

  const Equirectangular erp = splat::via_erp_camera(cam, 2.0);
  ASSERT_EQ(erp.height(), 252);
  splat::RenderOptions ro;
  ro.render_depth = false;
  splat::request_depth(o.depth_statistic, &ro);
  ro.dilation = splat::matched_dilation(cam, erp, ro.dilation);
  EXPECT_NEAR(ro.dilation, 0.3f * 4, 0.01);  // the view's 0.3 px^2 in ERP pixels, (2 x)^2 (the height rounds up)
  splat::RenderOutput erp_out;
  raster->forward(m, erp, T, ro, &erp_out);
  const splat::RenderOutput expected = splat::erp_render_to_pinhole(erp_out, cam);
  const cv::Mat bgr = splat::rgb_to_bgr8(expected.rgb.data(), 64, 48);
  ASSERT_EQ(cv::norm(via.bgr, bgr, cv::NORM_INF), 0.0) << "the ERP render resampled, byte for byte";
  const std::vector<float> range = splat::view_depth(expected, o.depth_statistic, o.min_alpha);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) ASSERT_EQ(via.depth.at<float>(y, x), range[y * 64 + x]) << x << "," << y;

  // The wall's geometry through the ERP (identity pose; median depth, which on oblique rays
  // picks a splat in front of the wall): z within 3 % of its distance everywhere, 1.5 % of
  // the direct render's, and a median error within 0.5 % of the direct one's (measured:
  // worst at the corners, 45 deg off axis).
  o.depth_kind = DepthKind::kZ;
  o.via_erp = 2.0f;
  const ViewImages z = render(m, cam, o);  // identity pose
  o.via_erp = 0.0f;
  const ViewImages z_direct = render(m, cam, o);
  std::vector<double> err_via, err_direct;
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) {
      ASSERT_NEAR(z.depth.at<float>(y, x), 2.0, 0.06) << x << "," << y;
      ASSERT_NEAR(z.depth.at<float>(y, x), z_direct.depth.at<float>(y, x), 0.03) << x << "," << y;
      err_via.push_back(std::abs(z.depth.at<float>(y, x) - 2.0) / 2.0);
      err_direct.push_back(std::abs(z_direct.depth.at<float>(y, x) - 2.0) / 2.0);
    }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  std::printf("[ depth    ] wall at 2 m, 64x48 pinhole, median depth: median z error %.3f %% via ERP, %.3f %% direct\n",
              100 * median(err_via), 100 * median(err_direct));
  EXPECT_LT(median(err_via), median(err_direct) + 0.005);
  // An ERP camera renders directly whatever via_erp says.
  const Equirectangular view_erp(64, 32);
  o.depth_kind = DepthKind::kRange;
  o.via_erp = 2.0f;
  const ViewImages e2 = render(m, view_erp, o);
  o.via_erp = 0.0f;
  EXPECT_EQ(cv::norm(e2.bgr, render(m, view_erp, o).bgr, cv::NORM_INF), 0.0);
  o.via_erp = 9.0f;
  EXPECT_THROW(o.check(), InputError);
  o.via_erp = -0.5f;
  EXPECT_THROW(o.check(), InputError);
}

const char* kGoodBody =
    R"({"T_wc": {"t": [0, 0, 0], "q": [0, 0, 0, 1]},
        "camera": {"model": "pinhole", "fx": 40, "fy": 40, "cx": 32, "cy": 24, "width": 64, "height": 48},
        "output": "depth16", "depth": "z"})";

TEST(RenderRequest, ParsesPinholeAndErp) {
  const RequestLimits limits;
  const RenderRequest r = parse_render_request(kGoodBody, limits);
  EXPECT_EQ(r.output, RenderOutputKind::kDepthPng16);
  EXPECT_EQ(r.depth_kind, DepthKind::kZ);
  EXPECT_EQ(r.depth_statistic, splat::kNavigationDepth);
  EXPECT_EQ(r.camera->width(), 64);
  EXPECT_EQ(r.camera->type(), CameraType::kPinhole);
  const RenderRequest e = parse_render_request(
      R"({"T_wc": {"t": [1, 2, 3], "q": [0, 0, 0.7071068, 0.7071068]}, "camera": {"model": "erp", "width": 128}})", limits);
  EXPECT_EQ(e.output, RenderOutputKind::kRgb);
  EXPECT_EQ(e.camera->height(), 64);
  EXPECT_NEAR(e.T_wc.t.z(), 3.0, 0);
  EXPECT_NEAR(e.T_wc.q.z(), std::sqrt(0.5), 1e-6);  // x y z w order

  // The compact spelling gives the same request.
  const RenderRequest c = parse_render_request(
      R"({"pose": [1, 2, 3, 0, 0, 0.7071068, 0.7071068], "erp": 128})", limits);
  EXPECT_EQ(c.camera->height(), 64);
  EXPECT_NEAR(c.T_wc.t.z(), 3.0, 0);
  EXPECT_NEAR(c.T_wc.q.z(), std::sqrt(0.5), 1e-6);
  const RenderRequest p = parse_render_request(
      R"({"pose": [0, 0, 0, 0, 0, 0, 1], "pinhole": [40, 41, 32, 24, 64, 48], "output": "depth32"})", limits);
  ASSERT_EQ(p.camera->type(), CameraType::kPinhole);
  const auto& pin = static_cast<const Pinhole&>(*p.camera);
  EXPECT_EQ(pin.fy(), 41);
  EXPECT_EQ(pin.cy(), 24);
  EXPECT_EQ(p.camera->height(), 48);
  EXPECT_EQ(parse_render_request(R"({"pose": [0, 0, 0, 0, 0, 0, 1], "erp": 64, "depth_statistic": "expected"})", limits)
                .depth_statistic,
            splat::DepthStatistic::kExpected);
  EXPECT_EQ(parse_render_request(R"({"pose": [0, 0, 0, 0, 0, 0, 1], "erp": 64, "depth_statistic": "median"})", limits)
                .depth_statistic,
            splat::DepthStatistic::kMedian);
  EXPECT_EQ(p.output, RenderOutputKind::kDepthF32);
  EXPECT_FALSE(p.via_erp.has_value());  // the service's default
  const RenderRequest v = parse_render_request(
      R"({"pose": [0, 0, 0, 0, 0, 0, 1], "pinhole": [40, 41, 32, 24, 64, 48], "via_erp": 1.5})", limits);
  ASSERT_TRUE(v.via_erp.has_value());
  EXPECT_EQ(*v.via_erp, 1.5f);
  EXPECT_NO_THROW(check_via_erp_size(*v.camera, *v.via_erp, limits));
  // 2 x 1000 px per radian: a 12568 x 6284 ERP behind a 64 x 48 view, over 4096 x 4096.
  const RenderRequest t = parse_render_request(
      R"({"pose": [0, 0, 0, 0, 0, 0, 1], "pinhole": [1000, 1000, 32, 24, 64, 48], "via_erp": 2})", limits);
  try {
    check_via_erp_size(*t.camera, *t.via_erp, limits);
    ADD_FAILURE() << "a 12568-pixel-wide ERP passed the limits";
  } catch (const BadRequest& e) {
    EXPECT_THAT(e.what(), HasSubstr("12568 x 6284 ERP image, over the limit"));
  }
  EXPECT_NO_THROW(check_via_erp_size(*t.camera, 0.0f, limits));  // direct: the view's own size
  EXPECT_NO_THROW(check_via_erp_size(*c.camera, 2.0f, limits));  // an ERP view renders directly
}

TEST(RenderRequest, RefusesEveryBadFieldWithItsName) {
  RequestLimits limits;
  const std::string cam = R"("camera": {"model": "erp", "width": 64})";
  const std::string pose = R"("T_wc": {"t": [0, 0, 0], "q": [0, 0, 0, 1]})";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"{", "not valid JSON"},
      {"[1, 2]", "must be a JSON object"},
      {"{" + cam + "}", "give the pose as \"T_wc\" or as \"pose\""},
      {"{" + pose + R"(, "pose": [0, 0, 0, 0, 0, 0, 1], )" + cam + "}", "give the pose as \"T_wc\" or as \"pose\", once"},
      {"{" + pose + "}", "give the camera as one of"},
      {"{" + pose + ", " + cam + R"(, "erp": 64})", "give the camera as one of"},
      {R"({"pose": [0, 0, 0, 0, 0, 1], )" + cam + "}", "pose must be an array of 7 numbers"},
      {R"({"pose": [0, 0, 0, 0, 0, 0, 3], )" + cam + "}", "pose[3..6] is not a unit quaternion"},
      {R"({"pose": [0, 0, 0, 0, 0, 0, 1], "pinhole": [1, 1, 0, 0, 4]})", "pinhole must be an array [fx, fy, cx, cy, width, height]"},
      {R"({"pose": [0, 0, 0, 0, 0, 0, 1], "pinhole": [1, 1, 0, 0, 4, 0]})", "pinhole.height must be a whole number"},
      {R"({"pose": [0, 0, 0, 0, 0, 0, 1], "pinhole": [1, 0, 0, 0, 4, 4]})", "pinhole: fx and fy must be > 0"},
      {R"({"pose": [0, 0, 0, 0, 0, 0, 1], "erp": 9000})", "erp must be a whole number in [1, 8192]"},
      {R"({"pose": [0, 0, 0, 0, 0, 0, 1], "erp": "wide"})", "erp must be a number"},
      {R"({"T_wc": {"t": [0, 0], "q": [0, 0, 0, 1]}, )" + cam + "}", "T_wc.t must be an array of 3"},
      {R"({"T_wc": {"t": [0, 0, 0], "q": [0, 0, 0, 2]}, )" + cam + "}", "not a unit quaternion"},
      {R"({"T_wc": {"t": [0, 0, 0], "q": [0, 0, 0, 0]}, )" + cam + "}", "not a unit quaternion"},
      {R"({"T_wc": {"t": [0, "a", 0], "q": [0, 0, 0, 1]}, )" + cam + "}", "T_wc.t[1] must be a number"},
      {R"({"T_wc": {"t": [0, 1e999, 0], "q": [0, 0, 0, 1]}, )" + cam + "}", "not valid JSON"},
      {"{" + pose + R"(, "camera": {"model": "fisheye", "width": 64}})", "camera.model 'fisheye' is unknown"},
      {"{" + pose + R"(, "camera": {"model": "erp", "width": 0}})", "camera.width must be a whole number"},
      {"{" + pose + R"(, "camera": {"model": "erp", "width": 64.5}})", "camera.width must be a whole number"},
      {"{" + pose + R"(, "camera": {"model": "erp", "width": 63}})", "must be even"},
      {"{" + pose + R"(, "camera": {"model": "erp", "width": 100000}})", "camera.width must be a whole number in [1, 8192]"},
      {"{" + pose + R"(, "camera": {"model": "erp", "width": 8192}})", "over the limit"},
      {"{" + pose + R"(, "camera": {"model": "pinhole", "fx": -1, "fy": 1, "cx": 0, "cy": 0, "width": 4, "height": 4}})",
       "camera: fx and fy must be > 0"},
      {"{" + pose + R"(, "camera": {"model": "pinhole", "fx": 1, "fy": 1, "cx": 0, "width": 4, "height": 4}})", "missing 'cy'"},
      {"{" + pose + R"(, "camera": {"model": "erp", "width": 64, "height": 32}})", "unknown key 'height'"},
      {"{" + pose + ", " + cam + R"(, "output": "jpeg"})", "output 'jpeg' is unknown"},
      {"{" + pose + ", " + cam + R"(, "depth": "z", "output": "depth32"})", "depth z needs a pinhole camera"},
      {"{" + pose + ", " + cam + R"(, "min_alpha": 0})", "min_alpha must be in (0, 1]"},
      {"{" + pose + ", " + cam + R"(, "depth_statistic": "mean"})", "depth_statistic: 'mean' is not a depth statistic"},
      {"{" + pose + ", " + cam + R"(, "depth_statistic": 1})", "depth_statistic must be"},
      {"{" + pose + ", " + cam + R"(, "outptu": "rgb"})", "unknown key 'outptu'"},
      {"{" + pose + ", " + cam + R"(, "via_erp": -1})", "via_erp must be in [0, 8]"},
      {"{" + pose + ", " + cam + R"(, "via_erp": 12})", "via_erp must be in [0, 8]"},
      {"{" + pose + ", " + cam + R"(, "via_erp": "two"})", "via_erp must be a number"},
      {"{" + pose + ", " + cam + ", \"pad\": \"" + std::string(70000, 'x') + "\"}", "request body over"},
  };
  for (const auto& [body, want] : cases) {
    try {
      parse_render_request(body, limits);
      ADD_FAILURE() << "accepted: " << body.substr(0, 200);
    } catch (const BadRequest& e) {
      EXPECT_THAT(e.what(), HasSubstr(want)) << body.substr(0, 200);
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos);  // one line
    }
  }
}

TEST(RenderService, LoopbackAddresses) {
  EXPECT_TRUE(is_loopback_address("127.0.0.1"));
  EXPECT_TRUE(is_loopback_address("127.3.2.1"));
  EXPECT_TRUE(is_loopback_address("::1"));
  EXPECT_TRUE(is_loopback_address("localhost"));
  EXPECT_FALSE(is_loopback_address("0.0.0.0"));
  EXPECT_FALSE(is_loopback_address("192.168.1.2"));
}

TEST(RenderService, AnAddressNotOfThisMachineOrAPortInUseIsAnInputError) {
  auto maps = std::make_shared<MapPublisher>();
  RenderServiceOptions o;
  o.quiet = true;
  o.bind = "203.0.113.1";  // TEST-NET-3: never an address of this machine
  o.port = 0;
  {
    RenderService s(maps, o);
    try {
      s.start();
      ADD_FAILURE() << "bound 203.0.113.1";
    } catch (const InputError& e) {
      EXPECT_THAT(e.what(), HasSubstr("203.0.113.1"));
    }
  }
  o.bind = "127.0.0.1";
  RenderService first(maps, o);
  o.port = first.start();
  RenderService second(maps, o);
  try {
    second.start();
    ADD_FAILURE() << "bound a port in use";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr(std::to_string(o.port)));
    EXPECT_THAT(e.what(), HasSubstr("in use"));
  }
}

struct Served {
  std::shared_ptr<MapPublisher> maps = std::make_shared<MapPublisher>();
  std::unique_ptr<RenderService> service;
  std::unique_ptr<httplib::Client> client;
  explicit Served(int render_threads = 1, const std::string& backend = "cpu", float via_erp = 0.0f) {
    RenderServiceOptions o;
    o.via_erp = via_erp;
    o.backend = backend;
    o.port = 0;
    o.quiet = true;
    o.render_threads = render_threads;
    service = std::make_unique<RenderService>(maps, o);
    const int port = service->start();
    client = std::make_unique<httplib::Client>("127.0.0.1", port);
    client->set_read_timeout(30, 0);
  }
};

TEST(RenderService, ServesTheMapAndRendersWhatARenderGives) {
  Served s;
  const splat::GaussianModel m = wall(2.0f);
  s.maps->publish(m, MapScale::kMetric, "wall", 7, true);
  auto meta = s.client->Get("/map");
  ASSERT_TRUE(meta);
  ASSERT_EQ(meta->status, 200);
  const nlohmann::json j = nlohmann::json::parse(meta->body);
  EXPECT_EQ(j["num_gaussians"].get<std::size_t>(), m.size());
  EXPECT_EQ(j["revision"].get<long long>(), 1);
  EXPECT_EQ(j["scale"].get<std::string>(), "metric");
  EXPECT_EQ(j["iterations"].get<long long>(), 7);
  EXPECT_NEAR(j["bounds_max"][2].get<double>(), 2.0, 1e-6);
  EXPECT_NEAR(j["bounds_min"][0].get<double>(), -3.0, 1e-5);

  const Pinhole cam(40, 40, 32, 24, 64, 48);
  ViewRenderOptions o;
  o.depth = true;
  o.depth_kind = DepthKind::kZ;
  const ViewImages direct = render(m, cam, o);
  auto res = s.client->Post("/render", kGoodBody, "application/json");
  ASSERT_TRUE(res);
  ASSERT_EQ(res->status, 200) << res->body;
  EXPECT_EQ(res->get_header_value("Content-Type"), "image/png");
  EXPECT_EQ(res->get_header_value("X-Odgs-Revision"), "1");
  EXPECT_EQ(res->get_header_value("X-Odgs-Depth"), "z");
  EXPECT_EQ(res->body, encode_png(depth_to_mm16(direct.depth)));  // the same bytes (any thread count)

  std::string body = kGoodBody;
  body.replace(body.find("depth16"), 7, "depth32");
  res = s.client->Post("/render", body, "application/json");
  ASSERT_TRUE(res && res->status == 200);
  EXPECT_EQ(res->body, float_image_bytes(direct.depth));
  body.replace(body.find("depth32"), 7, "rgb");
  res = s.client->Post("/render", body, "application/json");
  ASSERT_TRUE(res && res->status == 200);
  EXPECT_EQ(res->body, encode_png(direct.bgr));
  body.replace(body.find("\"rgb\""), 5, "\"alpha\"");
  res = s.client->Post("/render", body, "application/json");
  ASSERT_TRUE(res && res->status == 200);
  EXPECT_EQ(res->body, encode_png(alpha_to_8bit(direct.alpha)));
  // rgbd32: RGB8 (not BGR) then the float32 depth, from one render.
  body.replace(body.find("\"alpha\""), 7, "\"rgbd32\"");
  res = s.client->Post("/render", body, "application/json");
  ASSERT_TRUE(res && res->status == 200) << (res ? res->body : "no answer");
  ASSERT_EQ(res->body.size(), 64u * 48 * 7);
  EXPECT_EQ(res->body.substr(64 * 48 * 3), float_image_bytes(direct.depth));
  const cv::Vec3b centre = direct.bgr.at<cv::Vec3b>(24, 32);
  const std::size_t at = 3 * (24 * 64 + 32);
  EXPECT_EQ(static_cast<unsigned char>(res->body[at]), centre[2]);
  EXPECT_EQ(static_cast<unsigned char>(res->body[at + 2]), centre[0]);
  EXPECT_NE(centre[0], centre[2]);  // the wall is orange: the order is tested
  EXPECT_EQ(res->get_header_value("X-Odgs-Depth"), "z");
}

// A request's via_erp, or the service's default when it has none, renders the pinhole view
// through the ERP; an explicit 0 renders directly under a via-ERP default.
TEST(RenderService, PinholeViewsViaErpByRequestOrByDefault) {
  const splat::GaussianModel m = wall(2.0f);
  const Pinhole cam(40, 40, 32, 24, 64, 48);
  ViewRenderOptions o;
  const std::string direct = encode_png(render(m, cam, o).bgr);
  o.via_erp = 2.0f;
  const std::string via = encode_png(render(m, cam, o).bgr);
  ASSERT_NE(direct, via);  // the two paths differ, so the test can tell which one answered
  const std::string body = R"({"pose": [0, 0, 0, 0, 0, 0, 1], "pinhole": [40, 40, 32, 24, 64, 48])";
  for (float service_default : {0.0f, 2.0f}) {
    Served s(1, "cpu", service_default);
    s.maps->publish(m, MapScale::kMetric, "wall", 1, true);
    auto plain = s.client->Post("/render", body + "}", "application/json");
    auto asked = s.client->Post("/render", body + R"(, "via_erp": 2})", "application/json");
    auto off = s.client->Post("/render", body + R"(, "via_erp": 0})", "application/json");
    auto huge = s.client->Post("/render", R"({"pose": [0, 0, 0, 0, 0, 0, 1], "pinhole": [1200, 1200, 32, 24, 64, 48], "via_erp": 2})",
                               "application/json");
    ASSERT_TRUE(plain && asked && off && huge);
    ASSERT_EQ(plain->status, 200);
    EXPECT_EQ(plain->body, service_default > 0 ? via : direct) << "default " << service_default;
    EXPECT_EQ(plain->get_header_value("X-Odgs-Via-Erp").empty(), service_default == 0);
    ASSERT_EQ(asked->status, 200);
    EXPECT_EQ(asked->body, via);
    EXPECT_EQ(asked->get_header_value("X-Odgs-Via-Erp"), std::to_string(2.0f));
    ASSERT_EQ(off->status, 200);
    EXPECT_EQ(off->body, direct);
    EXPECT_EQ(huge->status, 400);
    EXPECT_THAT(huge->body, HasSubstr("ERP image, over the limit"));
  }
  RenderServiceOptions bad;
  bad.via_erp = 9.0f;
  EXPECT_THROW(bad.check(), InputError);
}

// The HTTP threads lower themselves to handler_nice before they answer, so a busy service
// yields the cores to the node's tracking; 0 leaves them as they are.
TEST(RenderService, AnsweringThreadsTakeTheirNiceness) {
  for (const int nice : {0, 7}) {
    std::atomic<int> seen{-100};
    RenderServiceOptions o;
    o.port = 0;
    o.quiet = true;
    o.handler_nice = nice;
    o.status = [&seen] {
      seen = ::getpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)));
      return Json{{"mode", "test"}};
    };
    const int base = ::getpriority(PRIO_PROCESS, 0);
    auto maps = std::make_shared<MapPublisher>();
    RenderService service(maps, o);
    httplib::Client client("127.0.0.1", service.start());
    auto res = client.Get("/status");
    ASSERT_TRUE(res && res->status == 200);
    EXPECT_EQ(seen.load(), nice > 0 ? std::max(base, nice) : base) << "handler_nice " << nice;
  }
  RenderServiceOptions bad;
  bad.handler_nice = 20;
  EXPECT_THROW(bad.check(), odgs::InputError);
}

TEST(RenderService, BadRequestsGetFourHundredsWithOneLine) {
  Served s;
  auto none = s.client->Get("/map");
  ASSERT_TRUE(none);
  EXPECT_EQ(none->status, 503);  // nothing published yet
  EXPECT_EQ(s.client->Post("/render", kGoodBody, "application/json")->status, 503);
  s.maps->publish(wall(2.0f, 1.0f), MapScale::kUnknown, "wall");
  struct Case {
    std::string method, path, body;
    int status;
    std::string want;
  };
  const std::vector<Case> cases = {
      {"POST", "/render", "{nope", 400, "not valid JSON"},
      {"POST", "/render", R"({"T_wc": {"t": [0, 0, 0], "q": [0, 0, 0, 3]}, "camera": {"model": "erp", "width": 64}})",
       400, "not a unit quaternion"},
      {"POST", "/render", R"({"T_wc": {"t": [0, 0, 0], "q": [0, 0, 0, 1]}, "camera": {"model": "erp", "width": 1000000}})",
       400, "camera.width"},
      {"POST", "/render", std::string(70 * 1024, ' '), 413, "too large"},
      {"GET", "/render", "", 405, "use POST"},
      {"POST", "/map", "{}", 405, "use GET"},
      {"GET", "/nowhere", "", 404, "no such path /nowhere"},
  };
  for (const Case& c : cases) {
    auto res = c.method == "GET" ? s.client->Get(c.path) : s.client->Post(c.path, c.body, "application/json");
    ASSERT_TRUE(res) << c.method << " " << c.path;
    EXPECT_EQ(res->status, c.status) << c.method << " " << c.path << ": " << res->body;
    EXPECT_THAT(res->body, HasSubstr(c.want)) << c.method << " " << c.path;
    EXPECT_EQ(res->body.find('\n'), res->body.size() - 1) << "one line: " << res->body;
  }
  EXPECT_GE(s.service->errors(), cases.size());
  // Still serving after all of that.
  EXPECT_EQ(s.client->Get("/map")->status, 200);
}

// A writer publishes walls of a colour that encodes their revision while readers render;
// each answer's colour must be the colour of the revision its header names.
void answers_come_from_one_whole_snapshot(const std::string& backend) {
  Served s(1, backend);
  auto colour_of = [](long long revision) { return static_cast<float>(revision % 8) / 8.0f + 0.05f; };
  s.maps->publish(wall(2.0f, 2.5f, 0.1f, colour_of(1), 0, 0), MapScale::kUnknown, "wall");
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (long long rev = 2; rev <= 40 && !done; ++rev) {
      EXPECT_EQ(s.maps->publish(wall(2.0f, 2.5f, 0.1f, colour_of(rev), 0, 0), MapScale::kUnknown, "wall"), rev);
      std::this_thread::sleep_for(std::chrono::milliseconds(3));
    }
  });
  const std::string body = R"({"T_wc": {"t": [0, 0, 0], "q": [0, 0, 0, 1]},
      "camera": {"model": "pinhole", "fx": 10, "fy": 10, "cx": 8, "cy": 6, "width": 16, "height": 12}})";
  std::set<long long> revisions;
  for (int k = 0; k < 40; ++k) {
    auto res = s.client->Post("/render", body, "application/json");
    ASSERT_TRUE(res && res->status == 200);
    const long long rev = std::stoll(res->get_header_value("X-Odgs-Revision"));
    revisions.insert(rev);
    const cv::Mat img = cv::imdecode(std::vector<uchar>(res->body.begin(), res->body.end()), cv::IMREAD_COLOR);
    for (int y = 0; y < img.rows; y += 3)
      for (int x = 0; x < img.cols; x += 3)
        ASSERT_NEAR(img.at<cv::Vec3b>(y, x)[2], colour_of(rev) * 255, 2.5) << "revision " << rev << " at " << x << "," << y;
  }
  done = true;
  writer.join();
  EXPECT_GE(revisions.size(), 2u);  // the answers did follow the writer
}

TEST(RenderService, EveryAnswerComesFromOneWholeSnapshot) { answers_come_from_one_whole_snapshot("cpu"); }

// The device backend's program (run on the CPU here): its rasterizers keep the last rendered
// snapshot resident on the device (Rasterizer::keep_resident), so a new revision, of the
// same size and perhaps at the freed one's address, must still be uploaded.
TEST(RenderService, AResidentMapIsReplacedWithEveryRevision) { answers_come_from_one_whole_snapshot("cuda-emulated"); }

}  // namespace
}  // namespace odgs::runtime
