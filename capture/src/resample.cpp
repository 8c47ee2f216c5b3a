#include "odgs/capture/resample.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "odgs/capture/conventions.h"

namespace odgs {
namespace {

// Channel c of ERP pixel (xi, yi), any integers: columns wrap over the seam, and over a pole
// the sphere continues on the opposite meridian (the row reflected, half a lap in longitude).
template <typename Pix>
float erp_tap(const cv::Mat& erp, int xi, int yi, int c) {
  const int W = erp.cols, H = erp.rows;
  if (yi < 0) {
    yi = std::min(-yi - 1, H - 1);
    xi += W / 2;
  } else if (yi >= H) {
    yi = std::max(2 * H - yi - 1, 0);
    xi += W / 2;
  }
  xi %= W;
  if (xi < 0) xi += W;
  return static_cast<float>(erp.ptr<Pix>(yi)[xi * erp.channels() + c]);
}

template <typename Pix>
void bilinear_erp(const cv::Mat& erp, double u, double v, float* out) {
  const int C = erp.channels();
  // Pixel centres sit at +0.5: convert to index space.
  const double x = u - 0.5, y = v - 0.5;
  const double fx = std::floor(x), fy = std::floor(y);
  const double ax = x - fx, ay = y - fy;
  const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
  auto fetch = [&](int xi, int yi, int c) { return erp_tap<Pix>(erp, xi, yi, c); };
  for (int c = 0; c < C; ++c) {
    const double top = (1 - ax) * fetch(x0, y0, c) + ax * fetch(x0 + 1, y0, c);
    const double bot = (1 - ax) * fetch(x0, y0 + 1, c) + ax * fetch(x0 + 1, y0 + 1, c);
    out[c] = static_cast<float>((1 - ay) * top + ay * bot);
  }
}

// Keys' cubic convolution weights at offsets -1, 0, 1, 2 from the left tap, a = -0.5
// (Catmull-Rom): interpolating, reproduces linear functions, sharper than bilinear.
void cubic_weights(double t, double* w) {
  constexpr double a = -0.5;
  auto near = [](double x) { return ((a + 2) * x - (a + 3)) * x * x + 1; };        // |x| <= 1
  auto far = [](double x) { return ((a * x - 5 * a) * x + 8 * a) * x - 4 * a; };  // 1 < |x| < 2
  w[0] = far(1 + t), w[1] = near(t), w[2] = near(1 - t), w[3] = far(2 - t);
}

template <typename Pix>
void bicubic_erp(const cv::Mat& erp, double u, double v, float* out) {
  const int C = erp.channels();
  const double x = u - 0.5, y = v - 0.5;
  const double fx = std::floor(x), fy = std::floor(y);
  const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
  double wx[4], wy[4];
  cubic_weights(x - fx, wx);
  cubic_weights(y - fy, wy);
  if (x0 >= 1 && x0 + 2 < erp.cols && y0 >= 1 && y0 + 2 < erp.rows) {  // no wrap, no pole: plain rows
    double acc[4] = {0, 0, 0, 0};
    for (int j = 0; j < 4; ++j) {
      const Pix* row = erp.ptr<Pix>(y0 - 1 + j) + (x0 - 1) * C;
      for (int c = 0; c < C; ++c)
        acc[c] += wy[j] * (wx[0] * row[c] + wx[1] * row[C + c] + wx[2] * row[2 * C + c] + wx[3] * row[3 * C + c]);
    }
    for (int c = 0; c < C; ++c) out[c] = static_cast<float>(acc[c]);
    return;
  }
  for (int c = 0; c < C; ++c) {
    double sum = 0;
    for (int j = 0; j < 4; ++j) {
      double row = 0;
      for (int i = 0; i < 4; ++i) row += wx[i] * erp_tap<Pix>(erp, x0 - 1 + i, y0 - 1 + j, c);
      sum += wy[j] * row;
    }
    out[c] = static_cast<float>(sum);
  }
}

template <typename Pix>
void bilinear_clamped(const cv::Mat& img, double u, double v, float* out) {
  const int W = img.cols, H = img.rows, C = img.channels();
  const double x = std::min(std::max(u - 0.5, 0.0), W - 1.0);
  const double y = std::min(std::max(v - 0.5, 0.0), H - 1.0);
  const int x0 = std::min(static_cast<int>(x), W - 1), y0 = std::min(static_cast<int>(y), H - 1);
  const int x1 = std::min(x0 + 1, W - 1), y1 = std::min(y0 + 1, H - 1);
  const double ax = x - x0, ay = y - y0;
  for (int c = 0; c < C; ++c) {
    const double top = (1 - ax) * img.ptr<Pix>(y0)[x0 * C + c] + ax * img.ptr<Pix>(y0)[x1 * C + c];
    const double bot = (1 - ax) * img.ptr<Pix>(y1)[x0 * C + c] + ax * img.ptr<Pix>(y1)[x1 * C + c];
    out[c] = static_cast<float>((1 - ay) * top + ay * bot);
  }
}

// Bilinear sample of cube face `face` at the continuous face pixel (u, v). Taps past the
// face border are taken from the face that the tap's direction falls on (bilinear there),
// so the stitched ERP has no seams along cube edges.
template <typename Pix>
void bilinear_cube(const std::array<cv::Mat, kNumCubeFaces>& faces, int face, double u, double v, float* out) {
  const cv::Mat& img = faces[face];
  const int S = img.cols, C = img.channels();
  const double x = u - 0.5, y = v - 0.5;
  const double fx = std::floor(x), fy = std::floor(y);
  const double ax = x - fx, ay = y - fy;
  const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
  float taps[4][4];
  for (int k = 0; k < 4; ++k) {
    const int xi = x0 + (k & 1), yi = y0 + (k >> 1);
    if (xi >= 0 && yi >= 0 && xi < S && yi < S) {
      for (int c = 0; c < C; ++c) taps[k][c] = static_cast<float>(img.ptr<Pix>(yi)[xi * C + c]);
      continue;
    }
    const Eigen::Vector3d d = cube_face_rotation(static_cast<CubeFace>(face)) *
                              Eigen::Vector3d((xi + 0.5) / (0.5 * S) - 1.0, (yi + 0.5) / (0.5 * S) - 1.0, 1.0);
    Eigen::Vector2d p;
    const int other = static_cast<int>(cube_face_of(d, S, &p));
    bilinear_clamped<Pix>(faces[other], p.x(), p.y(), taps[k]);
  }
  for (int c = 0; c < C; ++c) {
    const double top = (1 - ax) * taps[0][c] + ax * taps[1][c];
    const double bot = (1 - ax) * taps[2][c] + ax * taps[3][c];
    out[c] = static_cast<float>((1 - ay) * top + ay * bot);
  }
}

void store(cv::Mat& dst, int row, int col, const float* val) {
  const int C = dst.channels();
  if (dst.depth() == CV_8U) {
    for (int c = 0; c < C; ++c)
      dst.ptr<uchar>(row)[col * C + c] = cv::saturate_cast<uchar>(std::lround(val[c]));
  } else {
    for (int c = 0; c < C; ++c) dst.ptr<float>(row)[col * C + c] = val[c];
  }
}

void check_supported(const cv::Mat& img, const char* what) {
  if (img.empty() || (img.depth() != CV_8U && img.depth() != CV_32F) || img.channels() > 4) {
    throw std::invalid_argument(std::string(what) + ": need a non-empty CV_8U or CV_32F image with <= 4 channels");
  }
}

}  // namespace

void sample_erp_bilinear(const cv::Mat& erp, double u, double v, float* out) {
  if (erp.depth() == CV_8U) {
    bilinear_erp<uchar>(erp, u, v, out);
  } else if (erp.depth() == CV_32F) {
    bilinear_erp<float>(erp, u, v, out);
  } else {
    throw std::invalid_argument("sample_erp_bilinear: need a CV_8U or CV_32F image");
  }
}

void sample_erp_bicubic(const cv::Mat& erp, double u, double v, float* out) {
  if (erp.depth() == CV_8U) {
    bicubic_erp<uchar>(erp, u, v, out);
  } else if (erp.depth() == CV_32F) {
    bicubic_erp<float>(erp, u, v, out);
  } else {
    throw std::invalid_argument("sample_erp_bicubic: need a CV_8U or CV_32F image");
  }
}

cv::Mat erp_to_camera(const cv::Mat& erp, const CameraModel& target, const Eigen::Matrix3d& R_src_target) {
  check_supported(erp, "erp_to_camera");
  const Equirectangular src(erp.cols, erp.rows);
  cv::Mat out(target.height(), target.width(), erp.type(), cv::Scalar::all(0));
  float val[4];
  for (int j = 0; j < out.rows; ++j) {
    for (int i = 0; i < out.cols; ++i) {
      const Eigen::Vector3d d = R_src_target * target.unproject({i + 0.5, j + 0.5});
      Eigen::Vector2d p;
      if (!src.project(d, &p)) continue;
      sample_erp_bilinear(erp, p.x(), p.y(), val);
      store(out, j, i, val);
    }
  }
  return out;
}

std::array<cv::Mat, kNumCubeFaces> erp_to_cubemap(const cv::Mat& erp, int face_size) {
  std::array<cv::Mat, kNumCubeFaces> faces;
  const Pinhole face_cam = cube_face_camera(face_size);
  for (int f = 0; f < kNumCubeFaces; ++f) {
    faces[f] = erp_to_camera(erp, face_cam, cube_face_rotation(static_cast<CubeFace>(f)));
  }
  return faces;
}

CubeFace cube_face_of(const Eigen::Vector3d& d, int size, Eigen::Vector2d* pixel) {
  const Eigen::Vector3d a = d.cwiseAbs();
  CubeFace face;
  if (a.z() >= a.x() && a.z() >= a.y()) {
    face = d.z() > 0 ? CubeFace::kFront : CubeFace::kBack;
  } else if (a.x() >= a.y()) {
    face = d.x() > 0 ? CubeFace::kRight : CubeFace::kLeft;
  } else {
    face = d.y() < 0 ? CubeFace::kUp : CubeFace::kDown;
  }
  const Eigen::Vector3d local = cube_face_rotation(face).transpose() * d;
  cube_face_camera(size).project(local, pixel);
  return face;
}

cv::Mat cubemap_to_erp(const std::array<cv::Mat, kNumCubeFaces>& faces, int width) {
  const int size = faces[0].cols;
  for (const auto& f : faces) {
    check_supported(f, "cubemap_to_erp");
    if (f.cols != size || f.rows != size || f.type() != faces[0].type())
      throw std::invalid_argument("cubemap_to_erp: faces must be square, equal size and type");
  }
  const Equirectangular erp(width, width / 2);
  cv::Mat out(erp.height(), erp.width(), faces[0].type(), cv::Scalar::all(0));
  float val[4];
  for (int j = 0; j < out.rows; ++j) {
    for (int i = 0; i < out.cols; ++i) {
      Eigen::Vector2d p;
      const CubeFace face = cube_face_of(erp.unproject({i + 0.5, j + 0.5}), size, &p);
      if (faces[0].depth() == CV_8U) {
        bilinear_cube<uchar>(faces, static_cast<int>(face), p.x(), p.y(), val);
      } else {
        bilinear_cube<float>(faces, static_cast<int>(face), p.x(), p.y(), val);
      }
      store(out, j, i, val);
    }
  }
  return out;
}

}  // namespace odgs
