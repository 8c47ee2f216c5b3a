#pragma once
// Per-Gaussian projection maths of the rasterizer, forward and backward side by side
// (gsplat style: every forward function `f` has its vector-Jacobian product `f_vjp`).
// Header-only and templated on the scalar so the float rasterizer and the double
// finite-difference tests share one implementation. No Eigen: plain row-major arrays.
//
// Conventions (capture/include/odgs/capture/conventions.h): camera x right, y down,
// z forward; ERP u = W (0.5 + lon / 2 pi), v = H (0.5 - lat / pi), lon = atan2(x, z),
// lat = atan2(-y, rho), rho = sqrt(x^2 + z^2), r = |t|; pixel (i, j) centre at (i+.5, j+.5).
// Pinhole u = fx x / z + cx, v = fy y / z + cy.
//
// Maths: docs in ../shared/reference/odgs_method.md, sections 1.3-1.5 and 2.3-2.5.
//   Sigma2D = J R_cw Sigma3D R_cw^T J^T + 0.3 I   (J = pixel Jacobian of the projection)
//   conic   = Sigma2D^-1 = (A, B, C): power = -0.5 (A dx^2 + C dy^2) - B dx dy
// The mean-to-pixel gradient is in pixel units (no 0.5 W factor), and the covariance
// branch goes through the derivatives of J itself (method notes section 2.4).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <type_traits>

// Host and device: the CUDA backend's kernels call these same functions (issue 15), so every
// finite-difference test of the CPU path covers the GPU maths. Empty for the host compiler.
#if defined(__CUDACC__)
#define ODGS_HD __host__ __device__
#else
#define ODGS_HD
#endif

namespace odgs::splat::raster {

// 3DGS low-pass dilation added to Sigma2D, in pixels^2.
constexpr double kCovDilation = 0.3;
// cos(latitude) is clamped to at least this value in the u-row of the ERP Jacobian used
// for the covariance (|lat| > 89.94 deg). Without it Sigma_uu grows like sec^2(lat) and is
// infinite on the pole axis. The mean (u, v) itself is never clamped.
constexpr double kMinCosLat = 1e-3;
// Within rho < kPoleAxisEps * r of the pole axis the longitude is treated as locally
// constant (its derivatives, ~1/rho, are set to zero) so gradients stay finite there.
constexpr double kPoleAxisEps = 1e-6;
// Per-axis extent of the footprint, in standard deviations.
constexpr double kExtentSigma = 3.0;

template <typename T>
constexpr T kPiT = T(3.14159265358979323846264338327950288);

// ---------------------------------------------------------------------------------------
// Camera in rasterizer form.
template <typename T>
struct CameraParams {
  bool erp = true;
  int width = 0, height = 0;
  T fx = 0, fy = 0, cx = 0, cy = 0;  // pinhole only
  T R[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};  // world -> camera rotation R_cw, row-major
  T t[3] = {0, 0, 0};                    // world -> camera translation: p_cam = R p + t
  T centre[3] = {0, 0, 0};               // camera centre in the world
  // Low-pass dilation added to Sigma2D in this camera's pixels^2 (3DGS: 0.3). Rendering a
  // model at another angular resolution than it was trained at scales it (see
  // RenderOptions::dilation).
  T dilation = T(kCovDilation);
  // Reference dilation (evaluation renders of an ERP-trained model, pinhole cameras only):
  // when ref_erp_width > 0 each Gaussian gets the low-pass filter that `ref_dilation` px^2 was
  // in a ref_erp_width-wide ERP frame at its direction (latitude about ref_up, a unit vector
  // in this camera's frame), mapped into this camera's pixels and floored at `dilation` px^2.
  int ref_erp_width = 0;
  T ref_dilation = T(kCovDilation);
  T ref_up[3] = {0, -1, 0};
  // Pinhole: x/z and y/z are clamped to these bounds inside the covariance Jacobian
  // (3DGS's 1.3 tan(fov) guard, computed from the actual image bounds).
  T lim_x_lo = 0, lim_x_hi = 0, lim_y_lo = 0, lim_y_hi = 0;
  // Tiles rendered (RenderOptions::window): columns [win_tx0, win_tx1), rows [win_ty0,
  // win_ty1); win_tx1 == 0: all of them.
  int win_tx0 = 0, win_tx1 = 0, win_ty0 = 0, win_ty1 = 0;

  ODGS_HD void set_pinhole_limits() {
    const T m = T(0.15);
    lim_x_lo = -(cx + m * T(width)) / fx;
    lim_x_hi = (T(width) - cx + m * T(width)) / fx;
    lim_y_lo = -(cy + m * T(height)) / fy;
    lim_y_hi = (T(height) - cy + m * T(height)) / fy;
  }
};

// ---------------------------------------------------------------------------------------
// Small matrix helpers (row-major).
template <typename T>
ODGS_HD inline void mat3_vec(const T* M, const T* x, T* y) {
  const T a = M[0] * x[0] + M[1] * x[1] + M[2] * x[2];
  const T b = M[3] * x[0] + M[4] * x[1] + M[5] * x[2];
  const T c = M[6] * x[0] + M[7] * x[1] + M[8] * x[2];
  y[0] = a, y[1] = b, y[2] = c;
}
template <typename T>
ODGS_HD inline void mat3t_vec(const T* M, const T* x, T* y) {
  const T a = M[0] * x[0] + M[3] * x[1] + M[6] * x[2];
  const T b = M[1] * x[0] + M[4] * x[1] + M[7] * x[2];
  const T c = M[2] * x[0] + M[5] * x[1] + M[8] * x[2];
  y[0] = a, y[1] = b, y[2] = c;
}

// ---------------------------------------------------------------------------------------
// Quaternion (w x y z, unnormalised) -> rotation. A quaternion of (near) zero norm or a
// non-finite norm acts as the identity; its gradient is then taken at the unit identity.
template <typename T>
ODGS_HD inline void quat_normalise(const T* q, T* qn, T* inv_norm) {
  const T n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
  if (!(n2 > T(1e-24)) || !std::isfinite(n2)) {
    qn[0] = 1, qn[1] = 0, qn[2] = 0, qn[3] = 0;
    *inv_norm = T(1);
    return;
  }
  const T inv = T(1) / std::sqrt(n2);
  for (int k = 0; k < 4; ++k) qn[k] = q[k] * inv;
  *inv_norm = inv;
}

template <typename T>
ODGS_HD inline void quat_to_rotation(const T* qn, T* R) {
  const T w = qn[0], x = qn[1], y = qn[2], z = qn[3];
  R[0] = 1 - 2 * (y * y + z * z), R[1] = 2 * (x * y - w * z), R[2] = 2 * (x * z + w * y);
  R[3] = 2 * (x * y + w * z), R[4] = 1 - 2 * (x * x + z * z), R[5] = 2 * (y * z - w * x);
  R[6] = 2 * (x * z - w * y), R[7] = 2 * (y * z + w * x), R[8] = 1 - 2 * (x * x + y * y);
}

// dL/dR (3x3) -> dL/dq for the raw quaternion (through the normalisation).
template <typename T>
ODGS_HD inline void quat_to_rotation_vjp(const T* qn, T inv_norm, const T* g, T* dL_dq) {
  const T w = qn[0], x = qn[1], y = qn[2], z = qn[3];
  // dR/dw, dR/dx, dR/dy, dR/dz contracted with g.
  const T gw = 2 * (-z * g[1] + y * g[2] + z * g[3] - x * g[5] - y * g[6] + x * g[7]);
  const T gx = 2 * (y * g[1] + z * g[2] + y * g[3] - 2 * x * g[4] - w * g[5] + z * g[6] + w * g[7] - 2 * x * g[8]);
  const T gy = 2 * (-2 * y * g[0] + x * g[1] + w * g[2] + x * g[3] + z * g[5] - w * g[6] + z * g[7] - 2 * y * g[8]);
  const T gz = 2 * (-2 * z * g[0] - w * g[1] + x * g[2] + w * g[3] - 2 * z * g[4] + y * g[5] + x * g[6] + y * g[7]);
  const T gn[4] = {gw, gx, gy, gz};
  // qn = q / |q|: dL/dq = (gn - qn (qn . gn)) / |q|.
  const T dot = qn[0] * gn[0] + qn[1] * gn[1] + qn[2] * gn[2] + qn[3] * gn[3];
  for (int k = 0; k < 4; ++k) dL_dq[k] = (gn[k] - qn[k] * dot) * inv_norm;
}

// ---------------------------------------------------------------------------------------
// Sigma3D = (R S)(R S)^T from log-scales and the raw quaternion.
template <typename T>
struct Cov3d {
  T qn[4];
  T inv_norm;
  T R[9];      // rotation of the Gaussian
  T s[3];      // exp(log_scale)
  T L[9];      // R diag(s)
  T cov[9];    // full symmetric Sigma3D
};

template <typename T>
ODGS_HD inline void compute_cov3d(const T* log_scale, const T* quat, Cov3d<T>* c) {
  quat_normalise(quat, c->qn, &c->inv_norm);
  quat_to_rotation(c->qn, c->R);
  for (int k = 0; k < 3; ++k) c->s[k] = std::exp(log_scale[k]);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) c->L[3 * i + j] = c->R[3 * i + j] * c->s[j];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      c->cov[3 * i + j] = c->L[3 * i] * c->L[3 * j] + c->L[3 * i + 1] * c->L[3 * j + 1] + c->L[3 * i + 2] * c->L[3 * j + 2];
}

// dL/dSigma3D (symmetric 3x3) -> dL/dlog_scale, dL/dquat (raw).
template <typename T>
ODGS_HD inline void compute_cov3d_vjp(const Cov3d<T>& c, const T* dL_dcov, T* dL_dlog_scale, T* dL_dquat) {
  // Sigma = L L^T: dL/dL = 2 G L (G symmetric).
  T dL_dL[9];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      dL_dL[3 * i + j] =
          2 * (dL_dcov[3 * i] * c.L[j] + dL_dcov[3 * i + 1] * c.L[3 + j] + dL_dcov[3 * i + 2] * c.L[6 + j]);
  T dL_dR[9];
  for (int j = 0; j < 3; ++j) {
    T ds = 0;
    for (int i = 0; i < 3; ++i) {
      dL_dR[3 * i + j] = dL_dL[3 * i + j] * c.s[j];
      ds += dL_dL[3 * i + j] * c.R[3 * i + j];
    }
    dL_dlog_scale[j] = ds * c.s[j];
  }
  quat_to_rotation_vjp(c.qn, c.inv_norm, dL_dR, dL_dquat);
}

// ---------------------------------------------------------------------------------------
// atan2: std::atan2 for double; for float a Cephes-style atanf (rel. error ~1e-7, no libm
// call), which is a noticeable share of the per-Gaussian cost otherwise.
ODGS_HD inline double fast_atan2(double y, double x) { return std::atan2(y, x); }
ODGS_HD inline float fast_atan2(float y, float x) {
  const float ax = std::fabs(x), ay = std::fabs(y);
  const float mx = ax > ay ? ax : ay, mn = ax > ay ? ay : ax;
  if (!(mx > 0.0f)) return std::atan2(y, x);  // zeros (and NaN): the library's conventions
  float a = mn / mx, base = 0.0f;
  if (a > 0.41421356237f) {  // tan(pi/8): reduce to atan((a - 1)/(a + 1)) + pi/4
    a = (a - 1.0f) / (a + 1.0f);
    base = 0.78539816340f;
  }
  const float z = a * a;
  float r = (((8.05374449538e-2f * z - 1.38776856032e-1f) * z + 1.99777106478e-1f) * z - 3.33329491539e-1f) * z * a + a;
  r += base;
  if (ay > ax) r = 1.57079632679f - r;
  if (x < 0.0f) r = 3.14159265359f - r;
  return std::signbit(y) ? -r : r;
}

// ERP projection of a camera-frame point t (r > 0).
template <typename T>
ODGS_HD inline void erp_project(const T* t, int width, int height, T* u, T* v, T* lat) {
  const T rho = std::sqrt(t[0] * t[0] + t[2] * t[2]);
  const T lon = fast_atan2(t[0], t[2]);
  const T la = fast_atan2(-t[1], rho);
  *u = T(width) * (T(0.5) + lon / (T(2) * kPiT<T>));
  *v = T(height) * (T(0.5) - la / kPiT<T>);
  *lat = la;
}

// Geometry shared by the ERP Jacobian and its derivatives.
template <typename T>
struct ErpGeom {
  T x, y, z, rho, r2, r, cl, sl;  // cl = cos(lon) = z/rho, sl = sin(lon) = x/rho
  bool on_axis;                   // rho < kPoleAxisEps r: longitude derivatives zeroed
  bool clamped;                   // cos(lat) < kMinCosLat
};

template <typename T>
ODGS_HD inline ErpGeom<T> erp_geom(const T* t) {
  ErpGeom<T> g;
  g.x = t[0], g.y = t[1], g.z = t[2];
  const T rho2 = g.x * g.x + g.z * g.z;
  g.rho = std::sqrt(rho2);
  g.r2 = rho2 + g.y * g.y;
  g.r = std::sqrt(g.r2);
  g.on_axis = !(g.rho > T(kPoleAxisEps) * g.r);
  if (g.rho > T(0)) {
    g.cl = g.z / g.rho, g.sl = g.x / g.rho;
  } else {
    g.cl = 1, g.sl = 0;
  }
  g.clamped = g.rho < T(kMinCosLat) * g.r;
  return g;
}

// Exact pixel Jacobian d(u, v)/dt (2x3), used for the mean. Within kPoleAxisEps of the
// pole axis rho is floored so the (true, ~1/rho) u-derivative stays finite.
template <typename T>
ODGS_HD inline void erp_mean_jacobian(const T* t, int width, int height, T* P) {
  const ErpGeom<T> g = erp_geom(t);
  const T a = T(width) / (T(2) * kPiT<T>), b = T(height) / kPiT<T>;
  const T rho_s = g.on_axis ? T(kPoleAxisEps) * g.r : g.rho;
  P[0] = a * g.cl / rho_s, P[1] = 0, P[2] = -a * g.sl / rho_s;
  const T s = -b * g.y / g.r2;
  P[3] = s * g.sl, P[4] = b * g.rho / g.r2, P[5] = s * g.cl;
}

// Jacobian used for the covariance: the exact one (method notes 1.3) with cos(lat)
// clamped to kMinCosLat in the u-row. Sets *clamped.
template <typename T>
ODGS_HD inline void erp_cov_jacobian(const T* t, int width, int height, T* J, bool* clamped) {
  const ErpGeom<T> g = erp_geom(t);
  const T a = T(width) / (T(2) * kPiT<T>), b = T(height) / kPiT<T>;
  if (!g.clamped) {
    const T inv_rho2 = T(1) / (g.rho * g.rho);
    J[0] = a * g.z * inv_rho2, J[1] = 0, J[2] = -a * g.x * inv_rho2;
  } else {
    const T k = a / (g.r * T(kMinCosLat));
    J[0] = k * g.cl, J[1] = 0, J[2] = -k * g.sl;
  }
  const T s = -b * g.y / g.r2;
  J[3] = s * g.sl, J[4] = b * g.rho / g.r2, J[5] = s * g.cl;
  *clamped = g.clamped;
}

// dL/dJ (2x3) -> dL/dt through the derivatives of J. Unclamped: the closed-form second
// derivatives of method notes 2.4. Clamped (near the poles): the chain through
// k = a / (r cmin), cos(lon), sin(lon) and s = -b y / r^2, which stays finite as rho -> 0.
template <typename T>
ODGS_HD inline void erp_cov_jacobian_vjp_unit(const T* t, int width, int height, const T* gJ, T* dL_dt);

// Every derivative of J is homogeneous of degree -2 in t: evaluated on the unit vector
// t / r and divided by r^2, the powers r^4 rho^3 of the closed forms cannot overflow (they
// did for r >~ 1e8 in float: NaN mean gradients).
template <typename T>
ODGS_HD inline void erp_cov_jacobian_vjp(const T* t, int width, int height, const T* gJ, T* dL_dt) {
  const T m = std::max(std::abs(t[0]), std::max(std::abs(t[1]), std::abs(t[2])));
  if (!(m > T(0)) || !std::isfinite(m)) {
    dL_dt[0] = dL_dt[1] = dL_dt[2] = T(0);
    return;
  }
  const T s[3] = {t[0] / m, t[1] / m, t[2] / m};
  const T rs = std::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
  const T u[3] = {s[0] / rs, s[1] / rs, s[2] / rs};
  erp_cov_jacobian_vjp_unit(u, width, height, gJ, dL_dt);
  const T r = m * rs, inv_r2 = T(1) / r / r;
  for (int k = 0; k < 3; ++k) dL_dt[k] *= inv_r2;
}

template <typename T>
ODGS_HD inline void erp_cov_jacobian_vjp_unit(const T* t, int width, int height, const T* gJ, T* dL_dt) {
  const ErpGeom<T> g = erp_geom(t);
  const T a = T(width) / (T(2) * kPiT<T>), b = T(height) / kPiT<T>;
  const T x = g.x, y = g.y, z = g.z, rho = g.rho, r2 = g.r2;
  if (!g.clamped) {
    const T rho2 = rho * rho, rho3 = rho2 * rho, rho4 = rho2 * rho2, r4 = r2 * r2;
    const T d00x = -2 * a * x * z / rho4, d00z = a * (x * x - z * z) / rho4;
    const T d02x = a * (x * x - z * z) / rho4, d02z = 2 * a * x * z / rho4;
    const T d10x = b * y * (2 * x * x * rho2 - z * z * r2) / (rho3 * r4);
    const T d10y = b * x * (y * y - rho2) / (rho * r4);
    const T d10z = b * x * y * z * (r2 + 2 * rho2) / (rho3 * r4);
    const T d11x = b * x * (y * y - rho2) / (rho * r4);
    const T d11y = -2 * b * y * rho / r4;
    const T d11z = b * z * (y * y - rho2) / (rho * r4);
    const T d12x = d10z;
    const T d12y = b * z * (y * y - rho2) / (rho * r4);
    const T d12z = b * y * (2 * z * z * rho2 - x * x * r2) / (rho3 * r4);
    dL_dt[0] = gJ[0] * d00x + gJ[2] * d02x + gJ[3] * d10x + gJ[4] * d11x + gJ[5] * d12x;
    dL_dt[1] = gJ[3] * d10y + gJ[4] * d11y + gJ[5] * d12y;
    dL_dt[2] = gJ[0] * d00z + gJ[2] * d02z + gJ[3] * d10z + gJ[4] * d11z + gJ[5] * d12z;
    return;
  }
  const T r = g.r, cl = g.cl, sl = g.sl;
  // d(cos lon), d(sin lon) w.r.t. x and z (zero on the pole axis).
  T dcl_dx = 0, dcl_dz = 0, dsl_dx = 0, dsl_dz = 0;
  if (!g.on_axis) {
    dcl_dx = -sl * cl / rho, dcl_dz = sl * sl / rho;
    dsl_dx = cl * cl / rho, dsl_dz = -sl * cl / rho;
  }
  const T k = a / (r * T(kMinCosLat));
  const T dk[3] = {-k * x / r2, -k * y / r2, -k * z / r2};
  const T s = -b * y / r2;
  const T r4 = r2 * r2;
  const T ds[3] = {2 * b * y * x / r4, -b / r2 + 2 * b * y * y / r4, 2 * b * y * z / r4};
  const T dcl[3] = {dcl_dx, 0, dcl_dz}, dsl[3] = {dsl_dx, 0, dsl_dz};
  // J11 = b rho / r^2, d rho / d(x, z) = (sin lon, cos lon).
  const T d11[3] = {b * (sl / r2 - 2 * rho * x / r4), -2 * b * rho * y / r4, b * (cl / r2 - 2 * rho * z / r4)};
  for (int i = 0; i < 3; ++i) {
    dL_dt[i] = gJ[0] * (cl * dk[i] + k * dcl[i]) - gJ[2] * (sl * dk[i] + k * dsl[i]) +
               gJ[3] * (sl * ds[i] + s * dsl[i]) + gJ[4] * d11[i] + gJ[5] * (cl * ds[i] + s * dcl[i]);
  }
}

// ---------------------------------------------------------------------------------------
// Pinhole projection (z > 0).
template <typename T>
ODGS_HD inline void pinhole_project(const CameraParams<T>& cam, const T* t, T* u, T* v) {
  const T iz = T(1) / t[2];
  *u = cam.fx * t[0] * iz + cam.cx;
  *v = cam.fy * t[1] * iz + cam.cy;
}

template <typename T>
ODGS_HD inline void pinhole_mean_jacobian(const CameraParams<T>& cam, const T* t, T* P) {
  const T iz = T(1) / t[2];
  P[0] = cam.fx * iz, P[1] = 0, P[2] = -cam.fx * t[0] * iz * iz;
  P[3] = 0, P[4] = cam.fy * iz, P[5] = -cam.fy * t[1] * iz * iz;
}

// EWA Jacobian with the 3DGS frustum guard (x/z, y/z clamped to the camera's limits).
template <typename T>
ODGS_HD inline void pinhole_cov_jacobian(const CameraParams<T>& cam, const T* t, T* J) {
  const T z = t[2], iz = T(1) / z;
  const T X = std::fmin(std::fmax(t[0] * iz, cam.lim_x_lo), cam.lim_x_hi) * z;
  const T Y = std::fmin(std::fmax(t[1] * iz, cam.lim_y_lo), cam.lim_y_hi) * z;
  J[0] = cam.fx * iz, J[1] = 0, J[2] = -cam.fx * X * iz * iz;
  J[3] = 0, J[4] = cam.fy * iz, J[5] = -cam.fy * Y * iz * iz;
}

template <typename T>
ODGS_HD inline void pinhole_cov_jacobian_vjp(const CameraParams<T>& cam, const T* t, const T* gJ, T* dL_dt) {
  const T z = t[2], iz = T(1) / z, iz2 = iz * iz, iz3 = iz2 * iz;
  const T qx = t[0] * iz, qy = t[1] * iz;
  const bool cx = qx < cam.lim_x_lo || qx > cam.lim_x_hi;
  const bool cy = qy < cam.lim_y_lo || qy > cam.lim_y_hi;
  const T X = std::fmin(std::fmax(qx, cam.lim_x_lo), cam.lim_x_hi) * z;
  const T Y = std::fmin(std::fmax(qy, cam.lim_y_lo), cam.lim_y_hi) * z;
  // J02 = -fx X / z^2, with X = x (free) or X = c z (clamped).
  const T dJ02_dX = -cam.fx * iz2, dJ12_dY = -cam.fy * iz2;
  const T gX = gJ[2] * dJ02_dX, gY = gJ[5] * dJ12_dY;
  dL_dt[0] = cx ? T(0) : gX;
  dL_dt[1] = cy ? T(0) : gY;
  dL_dt[2] = -gJ[0] * cam.fx * iz2 - gJ[4] * cam.fy * iz2 + gJ[2] * 2 * cam.fx * X * iz3 +
             gJ[5] * 2 * cam.fy * Y * iz3 + (cx ? gX * (X * iz) : T(0)) + (cy ? gY * (Y * iz) : T(0));
}

// ---------------------------------------------------------------------------------------
// Sigma2D = M Sigma3D M^T + 0.3 I with M = J R_cw (2x3). Output (a, b, c) = (xx, xy, yy).
template <typename T>
ODGS_HD inline void compute_cov2d(const T* J, const T* R_cw, const T* cov3d, T* M, T* cov2d, T dilation = T(kCovDilation)) {
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j) M[3 * i + j] = J[3 * i] * R_cw[j] + J[3 * i + 1] * R_cw[3 + j] + J[3 * i + 2] * R_cw[6 + j];
  T MS[6];
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j) MS[3 * i + j] = M[3 * i] * cov3d[j] + M[3 * i + 1] * cov3d[3 + j] + M[3 * i + 2] * cov3d[6 + j];
  cov2d[0] = MS[0] * M[0] + MS[1] * M[1] + MS[2] * M[2] + dilation;
  cov2d[1] = MS[0] * M[3] + MS[1] * M[4] + MS[2] * M[5];
  cov2d[2] = MS[3] * M[3] + MS[4] * M[4] + MS[5] * M[5] + dilation;
}

// The reference dilation of CameraParams (ref_erp_width > 0) for a Gaussian at camera-frame
// position t with covariance Jacobian J (2x3, d(u,v)/dt): an ERP pixel at latitude phi spans
// s cos(phi) rad of arc east and s rad north (s = 2 pi / W_ref), so `ref_dilation` px^2 is the
// arc covariance ref_dilation s^2 diag(cos^2 phi, 1) in the (east, north) tangent basis; a
// small arc (a, b) moves t by |t| (a e + b n), so in pixels the filter is A diag(..) A^T with
// A = |t| J [e n]. Eigenvalues are floored at `dilation` (the camera's own anti-aliasing).
// Adds the result to cov2d (a, b, c).
template <typename T>
ODGS_HD inline void add_reference_dilation(const CameraParams<T>& cam, const T* t, const T* J, T* cov2d) {
  const T r = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
  const T b[3] = {t[0] / r, t[1] / r, t[2] / r};
  const T* up = cam.ref_up;
  const T sin_lat = std::clamp(b[0] * up[0] + b[1] * up[1] + b[2] * up[2], T(-1), T(1));
  const T cos2 = std::max(T(0), T(1) - sin_lat * sin_lat);
  // east = up x b (normalised), north = b x east.
  T e[3] = {up[1] * b[2] - up[2] * b[1], up[2] * b[0] - up[0] * b[2], up[0] * b[1] - up[1] * b[0]};
  T en = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
  if (!(en > T(1e-9))) {  // on the pole axis: any tangent direction (the east variance is 0)
    const T a[3] = {std::abs(b[0]) < T(0.9) ? T(1) : T(0), std::abs(b[0]) < T(0.9) ? T(0) : T(1), T(0)};
    e[0] = a[1] * b[2] - a[2] * b[1], e[1] = a[2] * b[0] - a[0] * b[2], e[2] = a[0] * b[1] - a[1] * b[0];
    en = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
  }
  for (T& x : e) x /= en;
  const T n[3] = {b[1] * e[2] - b[2] * e[1], b[2] * e[0] - b[0] * e[2], b[0] * e[1] - b[1] * e[0]};
  T A[4];  // row-major 2x2: A = r J [e n]
  for (int i = 0; i < 2; ++i) {
    A[2 * i] = r * (J[3 * i] * e[0] + J[3 * i + 1] * e[1] + J[3 * i + 2] * e[2]);
    A[2 * i + 1] = r * (J[3 * i] * n[0] + J[3 * i + 1] * n[1] + J[3 * i + 2] * n[2]);
  }
  const T s = T(2) * kPiT<T> / T(cam.ref_erp_width);
  const T ve = cam.ref_dilation * s * s * cos2, vn = cam.ref_dilation * s * s;
  T a = A[0] * A[0] * ve + A[1] * A[1] * vn;
  T c = A[2] * A[2] * ve + A[3] * A[3] * vn;
  T o = A[0] * A[2] * ve + A[1] * A[3] * vn;
  // Floor the eigenvalues at cam.dilation: Sigma = sum_k max(l_k, d) v_k v_k^T.
  const T half_tr = T(0.5) * (a + c), q = std::sqrt(T(0.25) * (a - c) * (a - c) + o * o);
  const T l1 = half_tr + q, l2 = half_tr - q, d = cam.dilation;
  if (l2 < d) {
    T v1[2] = {o, l1 - a};  // eigenvector of l1
    T vn1 = std::sqrt(v1[0] * v1[0] + v1[1] * v1[1]);
    if (!(vn1 > T(1e-30) * (std::abs(a) + std::abs(c) + T(1e-30)))) v1[0] = a >= c ? T(1) : T(0), v1[1] = a >= c ? T(0) : T(1), vn1 = T(1);
    v1[0] /= vn1, v1[1] /= vn1;
    const T m1 = std::max(l1, d), m2 = d;  // l2 < d here
    a = m1 * v1[0] * v1[0] + m2 * v1[1] * v1[1];
    c = m1 * v1[1] * v1[1] + m2 * v1[0] * v1[0];
    o = (m1 - m2) * v1[0] * v1[1];
  }
  cov2d[0] += a, cov2d[1] += o, cov2d[2] += c;
}

// dL/d(a, b, c) (b = the single off-diagonal parameter) -> dL/dSigma3D (full symmetric),
// dL/dJ (through M = J R_cw).
template <typename T>
ODGS_HD inline void compute_cov2d_vjp(const T* M, const T* R_cw, const T* cov3d, const T* dL_dcov2d, T* dL_dcov3d, T* dL_dJ) {
  const T G[4] = {dL_dcov2d[0], T(0.5) * dL_dcov2d[1], T(0.5) * dL_dcov2d[1], dL_dcov2d[2]};
  // dL/dSigma3D = M^T G M.
  T GM[6];
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j) GM[3 * i + j] = G[2 * i] * M[j] + G[2 * i + 1] * M[3 + j];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) dL_dcov3d[3 * i + j] = M[i] * GM[j] + M[3 + i] * GM[3 + j];
  // dL/dM = 2 G M Sigma3D, dL/dJ = dL/dM R_cw^T.
  T dL_dM[6];
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j)
      dL_dM[3 * i + j] = 2 * (GM[3 * i] * cov3d[j] + GM[3 * i + 1] * cov3d[3 + j] + GM[3 * i + 2] * cov3d[6 + j]);
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j)
      dL_dJ[3 * i + j] = dL_dM[3 * i] * R_cw[3 * j] + dL_dM[3 * i + 1] * R_cw[3 * j + 1] + dL_dM[3 * i + 2] * R_cw[3 * j + 2];
}

// Conic (A, B, C) of Sigma2D (a, b, c); returns det.
template <typename T>
ODGS_HD inline T compute_conic(const T* cov2d, T* conic) {
  const T det = cov2d[0] * cov2d[2] - cov2d[1] * cov2d[1];
  const T inv = T(1) / det;
  conic[0] = cov2d[2] * inv, conic[1] = -cov2d[1] * inv, conic[2] = cov2d[0] * inv;
  return det;
}

// dL/dSigma2D from dL/dconic: with Q = Sigma^-1 = [[A, B], [B, C]] and G = [[gA, gB/2],
// [gB/2, gC]] (B appears twice in Q), dQ = -Q dSigma Q gives dL/dSigma = -Q G Q, so
// dL/da = -(QGQ)00, dL/db = -2 (QGQ)01, dL/dc = -(QGQ)11. Written from the conic itself:
// the cofactor form (entries / det^2) overflows for large footprints (det^2 > FLT_MAX from
// det ~ 2e19, i.e. sigma ~ 7e4 px) and silently gave zero or NaN gradients.
template <typename T>
ODGS_HD inline void compute_conic_vjp(const T* conic, const T* dL_dconic, T* dL_dcov2d) {
  const T A = conic[0], B = conic[1], C = conic[2];
  const T gA = dL_dconic[0], hB = T(0.5) * dL_dconic[1], gC = dL_dconic[2];
  const T qg00 = A * gA + B * hB, qg01 = A * hB + B * gC;  // (Q G) row 0
  const T qg10 = B * gA + C * hB, qg11 = B * hB + C * gC;  // (Q G) row 1
  dL_dcov2d[0] = -(qg00 * A + qg01 * B);
  dL_dcov2d[1] = -2 * (qg00 * B + qg01 * C);
  dL_dcov2d[2] = -(qg10 * B + qg11 * C);
}

// ---------------------------------------------------------------------------------------
// Spherical harmonics (3DGS constants and basis order), evaluated on a unit direction.
template <typename T>
struct ShConst {
  // Functions, not static arrays: a static constexpr array has no definition in device code.
  static constexpr T C0 = T(0.28209479177387814);
  static constexpr T C1 = T(0.4886025119029199);
  ODGS_HD static constexpr T C2(int k) {
    return k == 0 ? T(1.0925484305920792) : k == 1 ? T(-1.0925484305920792) : k == 2 ? T(0.31539156525252005)
         : k == 3 ? T(-1.0925484305920792) : T(0.5462742152960396);
  }
  ODGS_HD static constexpr T C3(int k) {
    return k == 0 ? T(-0.5900435899266435) : k == 1 ? T(2.890611442640554) : k == 2 ? T(-0.4570457994644658)
         : k == 3 ? T(0.3731763325901154) : k == 4 ? T(-0.4570457994644658) : k == 5 ? T(1.445305721320277)
         : T(-0.5900435899266435);
  }
};

// Basis values Y[k] and their partial derivatives dY[k][0..2] w.r.t. (x, y, z) treated
// as independent (the normalisation is applied by the caller). Fills (deg+1)^2 entries.
template <typename T>
ODGS_HD inline void sh_basis(int deg, const T* d, T* Y, T (*dY)[3]) {
  using C = ShConst<T>;
  const T x = d[0], y = d[1], z = d[2];
  Y[0] = C::C0;
  if (dY) dY[0][0] = dY[0][1] = dY[0][2] = 0;
  if (deg < 1) return;
  Y[1] = -C::C1 * y, Y[2] = C::C1 * z, Y[3] = -C::C1 * x;
  if (dY) {
    dY[1][0] = 0, dY[1][1] = -C::C1, dY[1][2] = 0;
    dY[2][0] = 0, dY[2][1] = 0, dY[2][2] = C::C1;
    dY[3][0] = -C::C1, dY[3][1] = 0, dY[3][2] = 0;
  }
  if (deg < 2) return;
  const T xx = x * x, yy = y * y, zz = z * z;
  Y[4] = C::C2(0) * x * y;
  Y[5] = C::C2(1) * y * z;
  Y[6] = C::C2(2) * (2 * zz - xx - yy);
  Y[7] = C::C2(3) * x * z;
  Y[8] = C::C2(4) * (xx - yy);
  if (dY) {
    dY[4][0] = C::C2(0) * y, dY[4][1] = C::C2(0) * x, dY[4][2] = 0;
    dY[5][0] = 0, dY[5][1] = C::C2(1) * z, dY[5][2] = C::C2(1) * y;
    dY[6][0] = -2 * C::C2(2) * x, dY[6][1] = -2 * C::C2(2) * y, dY[6][2] = 4 * C::C2(2) * z;
    dY[7][0] = C::C2(3) * z, dY[7][1] = 0, dY[7][2] = C::C2(3) * x;
    dY[8][0] = 2 * C::C2(4) * x, dY[8][1] = -2 * C::C2(4) * y, dY[8][2] = 0;
  }
  if (deg < 3) return;
  Y[9] = C::C3(0) * y * (3 * xx - yy);
  Y[10] = C::C3(1) * x * y * z;
  Y[11] = C::C3(2) * y * (4 * zz - xx - yy);
  Y[12] = C::C3(3) * z * (2 * zz - 3 * xx - 3 * yy);
  Y[13] = C::C3(4) * x * (4 * zz - xx - yy);
  Y[14] = C::C3(5) * z * (xx - yy);
  Y[15] = C::C3(6) * x * (xx - 3 * yy);
  if (dY) {
    dY[9][0] = C::C3(0) * 6 * x * y, dY[9][1] = C::C3(0) * (3 * xx - 3 * yy), dY[9][2] = 0;
    dY[10][0] = C::C3(1) * y * z, dY[10][1] = C::C3(1) * x * z, dY[10][2] = C::C3(1) * x * y;
    dY[11][0] = C::C3(2) * (-2 * x * y), dY[11][1] = C::C3(2) * (4 * zz - xx - 3 * yy), dY[11][2] = C::C3(2) * 8 * y * z;
    dY[12][0] = C::C3(3) * (-6 * x * z), dY[12][1] = C::C3(3) * (-6 * y * z),
    dY[12][2] = C::C3(3) * (6 * zz - 3 * xx - 3 * yy);
    dY[13][0] = C::C3(4) * (4 * zz - 3 * xx - yy), dY[13][1] = C::C3(4) * (-2 * x * y), dY[13][2] = C::C3(4) * 8 * x * z;
    dY[14][0] = C::C3(5) * 2 * x * z, dY[14][1] = C::C3(5) * (-2 * y * z), dY[14][2] = C::C3(5) * (xx - yy);
    dY[15][0] = C::C3(6) * (3 * xx - 3 * yy), dY[15][1] = C::C3(6) * (-6 * x * y), dY[15][2] = 0;
  }
}

// Colour = max(0, sum_k Y_k sh_k + 0.5) per channel for the view direction from the
// camera centre to the mean (world frame). clamp_mask bit c set when channel c clamped.
// Straight-line (basis values stay in registers: a vectorised read of a just-written Y
// array stalls on store forwarding and cost ~3x the arithmetic).
template <typename T>
ODGS_HD inline void sh_to_color(int deg, const T* sh, const T* d, T* rgb, std::uint8_t* clamp_mask) {
  using C = ShConst<T>;
  T r = C::C0 * sh[0], g = C::C0 * sh[1], b = C::C0 * sh[2];
  auto acc = [&](int k, T y) {
    r += y * sh[3 * k], g += y * sh[3 * k + 1], b += y * sh[3 * k + 2];
  };
  const T x = d[0], y = d[1], z = d[2];
  if (deg >= 1) {
    acc(1, -C::C1 * y), acc(2, C::C1 * z), acc(3, -C::C1 * x);
    if (deg >= 2) {
      const T xx = x * x, yy = y * y, zz = z * z;
      acc(4, C::C2(0) * x * y), acc(5, C::C2(1) * y * z), acc(6, C::C2(2) * (2 * zz - xx - yy));
      acc(7, C::C2(3) * x * z), acc(8, C::C2(4) * (xx - yy));
      if (deg >= 3) {
        acc(9, C::C3(0) * y * (3 * xx - yy)), acc(10, C::C3(1) * x * y * z);
        acc(11, C::C3(2) * y * (4 * zz - xx - yy)), acc(12, C::C3(3) * z * (2 * zz - 3 * xx - 3 * yy));
        acc(13, C::C3(4) * x * (4 * zz - xx - yy)), acc(14, C::C3(5) * z * (xx - yy));
        acc(15, C::C3(6) * x * (xx - 3 * yy));
      }
    }
  }
  const T c[3] = {r + T(0.5), g + T(0.5), b + T(0.5)};
  std::uint8_t mask = 0;
  for (int ch = 0; ch < 3; ++ch) {
    const bool neg = c[ch] < T(0);
    rgb[ch] = neg ? T(0) : c[ch];
    mask |= std::uint8_t(neg ? (1u << ch) : 0u);
  }
  *clamp_mask = mask;
}

// dL/drgb -> dL/dsh (first (deg+1)^2 coefficients, rest untouched) and dL/dmean through
// the direction dir = (mean - centre) / dist.
template <typename T>
ODGS_HD inline void sh_to_color_vjp(int deg, const T* sh, const T* dir_unit, T dist, std::uint8_t clamp_mask, const T* dL_drgb,
                            T* dL_dsh, T* dL_dmean) {
  T Y[16], dY[16][3];
  sh_basis<T>(deg, dir_unit, Y, dY);
  const int nk = (deg + 1) * (deg + 1);
  T g[3];
  for (int ch = 0; ch < 3; ++ch) g[ch] = (clamp_mask >> ch) & 1u ? T(0) : dL_drgb[ch];
  T dL_ddir[3] = {0, 0, 0};
  for (int k = 0; k < nk; ++k) {
    T gk = 0;
    for (int ch = 0; ch < 3; ++ch) {
      dL_dsh[3 * k + ch] = Y[k] * g[ch];
      gk += sh[3 * k + ch] * g[ch];
    }
    for (int i = 0; i < 3; ++i) dL_ddir[i] += dY[k][i] * gk;
  }
  const T dot = dL_ddir[0] * dir_unit[0] + dL_ddir[1] * dir_unit[1] + dL_ddir[2] * dir_unit[2];
  for (int i = 0; i < 3; ++i) dL_dmean[i] += (dL_ddir[i] - dir_unit[i] * dot) / dist;
}

// ---------------------------------------------------------------------------------------
// The whole per-Gaussian projection (mean -> pixel, covariance -> conic), for one camera.
enum class ProjectStatus : std::uint8_t { kOk = 0, kNonFinite, kNear, kDegenerate };

template <typename T>
struct Projected {
  T t[3];        // camera-frame mean
  T r;           // radial distance |t|
  T u, v;        // pixel position of the mean
  T lat;         // latitude in this camera (0 for pinhole)
  T J[6];        // covariance Jacobian (2x3)
  T M[6];        // J R_cw
  T cov2d[3];    // dilated Sigma2D (a, b, c)
  T conic[3];    // (A, B, C)
  T det;
  Cov3d<T> c3;
  bool pole_clamped;
};

// Branch-free: an exponent field of all ones marks Inf / NaN.
template <typename T>
ODGS_HD inline bool all_finite(const T* p, int n) {
  using U = typename std::conditional<sizeof(T) == 4, std::uint32_t, std::uint64_t>::type;
  constexpr U kExp = sizeof(T) == 4 ? U(0x7f800000u) : U(0x7ff0000000000000ull);
  U bad = 0;
  for (int k = 0; k < n; ++k) {
    U b;
    std::memcpy(&b, p + k, sizeof(T));
    bad |= U((b & kExp) == kExp);
  }
  return bad == 0;
}

// True when the camera centre lies inside the Gaussian's kInsideSigma ellipsoid. A Gaussian
// around the camera has no image under the local affine projection (on the tangent plane
// or the image plane): it would draw a screen-filling splat of alpha ~ opacity whose colour
// depends only on the direction to its far-away mean, a background that optimisation can
// grow without bound (seen: 1e8 m Gaussians around every camera of a log, 8 dB lost on
// held-out views). So it is culled like a Gaussian behind the near plane.
constexpr double kInsideSigma = 1.0;
template <typename T>
ODGS_HD inline bool camera_inside(const CameraParams<T>& cam, const Projected<T>& p) {
  T w[3], g[3];
  mat3t_vec(cam.R, p.t, w);    // mean - camera centre, world frame
  mat3t_vec(p.c3.R, w, g);     // ... in the Gaussian's axes
  T d2 = T(0);
  for (int k = 0; k < 3; ++k) d2 += (g[k] / p.c3.s[k]) * (g[k] / p.c3.s[k]);
  return d2 < T(kInsideSigma * kInsideSigma);
}

// Geometry of one Gaussian. Near culling: ERP r <= near, pinhole z <= near, and a camera
// inside the Gaussian (camera_inside).
// with_pixel = false skips (u, v, lat) (the backward needs only the rest).
template <typename T>
ODGS_HD inline ProjectStatus project_gaussian(const CameraParams<T>& cam, const T* mean, const T* log_scale, const T* quat,
                                      T near, Projected<T>* p, bool with_pixel = true) {
  if (!all_finite(mean, 3) || !all_finite(log_scale, 3) || !all_finite(quat, 4)) return ProjectStatus::kNonFinite;
  T tc[3];
  mat3_vec(cam.R, mean, tc);
  for (int k = 0; k < 3; ++k) p->t[k] = tc[k] + cam.t[k];
  p->r = std::sqrt(p->t[0] * p->t[0] + p->t[1] * p->t[1] + p->t[2] * p->t[2]);
  if (cam.erp) {
    if (!(p->r > near)) return ProjectStatus::kNear;
    if (with_pixel)
      erp_project(p->t, cam.width, cam.height, &p->u, &p->v, &p->lat);
    else
      p->u = p->v = p->lat = T(0);
    erp_cov_jacobian(p->t, cam.width, cam.height, p->J, &p->pole_clamped);
  } else {
    if (!(p->t[2] > near)) return ProjectStatus::kNear;
    pinhole_project(cam, p->t, &p->u, &p->v);
    pinhole_cov_jacobian(cam, p->t, p->J);
    p->lat = 0;
    p->pole_clamped = false;
  }
  compute_cov3d(log_scale, quat, &p->c3);
  if (camera_inside(cam, *p)) return ProjectStatus::kNear;
  if (!cam.erp && cam.ref_erp_width > 0) {
    compute_cov2d(p->J, cam.R, p->c3.cov, p->M, p->cov2d, T(0));
    add_reference_dilation(cam, p->t, p->J, p->cov2d);
  } else {
    compute_cov2d(p->J, cam.R, p->c3.cov, p->M, p->cov2d, cam.dilation);
  }
  p->det = compute_conic(p->cov2d, p->conic);
  // det = +inf passes "> 0" and gives a zero conic: a flat box of alpha = opacity. Cull it.
  if (!(p->det > T(0)) || !std::isfinite(p->det) || !all_finite(p->cov2d, 3) || !all_finite(p->conic, 3) ||
      !std::isfinite(p->u) ||
      !std::isfinite(p->v))
    return ProjectStatus::kDegenerate;
  return ProjectStatus::kOk;
}

// Camera-rotation gradient of one Gaussian, for the right perturbation R_wc' = R_wc Exp(phi)
// (phi in the camera frame): R_cw' = (I - [phi]x) R_cw, so the camera-frame mean moves by
// dt = t x phi and M = J R_cw by -J [phi]x R_cw (J itself changes only through t). With
// dL/dt the whole camera-frame mean gradient (pixel, depth and the J chain) and dL/dJ that of
// compute_cov2d_vjp:
//   dL/dphi = dL/dt x t + vee(B - B^T),  B = dL/dJ^T J (3x3; = 2 Sigma_cam dL/dSigma_cam),
// vee([a]x) = a. The translation half needs no per-Gaussian term: everything depends on
// mean - centre, so dL/drho = -R_cw sum dL/dmean (rasterizer backward).
template <typename T>
ODGS_HD inline void camera_rotation_vjp(const T* t, const T* dL_dt, const T* J, const T* dL_dJ, T* dL_dphi) {
  auto B = [&](int i, int j) { return dL_dJ[i] * J[j] + dL_dJ[3 + i] * J[3 + j]; };
  dL_dphi[0] = dL_dt[1] * t[2] - dL_dt[2] * t[1] + B(2, 1) - B(1, 2);
  dL_dphi[1] = dL_dt[2] * t[0] - dL_dt[0] * t[2] + B(0, 2) - B(2, 0);
  dL_dphi[2] = dL_dt[0] * t[1] - dL_dt[1] * t[0] + B(1, 0) - B(0, 1);
}

// Backward of project_gaussian: given dL/d(u, v), dL/dconic and dL/dr, accumulates
// dL/dmean and writes dL/dlog_scale, dL/dquat, and (when dL_dphi is not null) this
// Gaussian's camera-rotation gradient (camera_rotation_vjp).
template <typename T>
ODGS_HD inline void project_gaussian_vjp(const CameraParams<T>& cam, const Projected<T>& p, const T* dL_duv, const T* dL_dconic,
                                 T dL_dr, T* dL_dmean, T* dL_dlog_scale, T* dL_dquat, T* dL_dphi = nullptr) {
  T dL_dt[3];
  T P[6];
  if (cam.erp)
    erp_mean_jacobian(p.t, cam.width, cam.height, P);
  else
    pinhole_mean_jacobian(cam, p.t, P);
  for (int i = 0; i < 3; ++i) dL_dt[i] = P[i] * dL_duv[0] + P[3 + i] * dL_duv[1];
  if (p.r > T(0))
    for (int i = 0; i < 3; ++i) dL_dt[i] += dL_dr * p.t[i] / p.r;
  T dL_dcov2d[3], dL_dcov3d[9], dL_dJ[6], dJ_dt[3];
  compute_conic_vjp(p.conic, dL_dconic, dL_dcov2d);
  compute_cov2d_vjp(p.M, cam.R, p.c3.cov, dL_dcov2d, dL_dcov3d, dL_dJ);
  if (cam.erp)
    erp_cov_jacobian_vjp(p.t, cam.width, cam.height, dL_dJ, dJ_dt);
  else
    pinhole_cov_jacobian_vjp(cam, p.t, dL_dJ, dJ_dt);
  for (int i = 0; i < 3; ++i) dL_dt[i] += dJ_dt[i];
  if (dL_dphi) camera_rotation_vjp(p.t, dL_dt, p.J, dL_dJ, dL_dphi);
  T dm[3];
  mat3t_vec(cam.R, dL_dt, dm);
  for (int i = 0; i < 3; ++i) dL_dmean[i] += dm[i];
  compute_cov3d_vjp(p.c3, dL_dcov3d, dL_dlog_scale, dL_dquat);
}

}  // namespace odgs::splat::raster
