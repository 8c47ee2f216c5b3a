// Metric scale from a known camera height: the floor under the keyframes (lowest dominant
// level of the points below them, then RANSAC + least squares on that level).
#include "odgs/slam/metric_scale.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <random>

#include "odgs/capture/conventions.h"
#include "odgs/capture/error.h"

namespace odgs::slam {
namespace {

constexpr double kDeg = kPi<double> / 180.0;

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

bool finite(const Eigen::Vector3d& x) { return x.allFinite(); }

std::vector<Pose> finite_poses(const std::vector<Pose>& T_wc) {
  std::vector<Pose> out;
  for (const Pose& T : T_wc)
    if (T.is_finite()) out.push_back(T);
  return out;
}

// Sum of the cameras' +y axes (world): its length / count says how well they agree.
Eigen::Vector3d sum_of_down_axes(const std::vector<Pose>& T_wc) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Pose& T : T_wc) sum += T.q * Eigen::Vector3d::UnitY();
  return sum;
}

std::string fmt(double x, int decimals = 1) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, x);
  return buf;
}

// The points under some keyframe (steeply enough below its horizon, not too far), and a
// rough camera height in map units to size the bands with.
struct Candidates {
  std::vector<int> index;
  double rough_height = 0;
};

Candidates select_candidates(const Points3d& points, const std::vector<Pose>& T_wc, const Eigen::Vector3d& mean_down,
                             const GroundPlaneOptions& o) {
  const double min_sin = std::sin(o.min_depression_deg * kDeg);
  std::vector<Eigen::Vector3d> down;
  for (const Pose& T : T_wc) down.push_back(T.q * Eigen::Vector3d::UnitY());
  std::vector<int> index;
  std::vector<double> dist, depth;  // to the nearest keyframe the point is below
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!finite(points[i])) continue;
    double best = std::numeric_limits<double>::infinity(), best_depth = 0;
    for (std::size_t c = 0; c < T_wc.size(); ++c) {
      const Eigen::Vector3d v = points[i] - T_wc[c].t;
      const double r = v.norm();
      if (!(r > 0) || v.dot(down[c]) < min_sin * r || r >= best) continue;
      best = r;
      best_depth = v.dot(mean_down);
    }
    if (!std::isfinite(best)) continue;
    index.push_back(static_cast<int>(i));
    dist.push_back(best);
    depth.push_back(best_depth);
  }
  const double max_dist = o.max_distance_factor * median(dist);
  std::size_t near = 0;
  for (double x : dist) near += x <= max_dist;
  // A deterministic stride keeps the quadratic neighbour searches bounded.
  const std::size_t max_n = static_cast<std::size_t>(o.max_candidates);
  const std::size_t stride = std::max<std::size_t>(1, (near + max_n - 1) / max_n);
  Candidates out;
  std::vector<double> kept_depth;
  for (std::size_t k = 0, seen = 0; k < index.size(); ++k) {
    if (dist[k] > max_dist || seen++ % stride != 0) continue;
    out.index.push_back(index[k]);
    kept_depth.push_back(depth[k]);
  }
  out.rough_height = median(kept_depth);
  return out;
}

struct Hypothesis {
  Plane plane;
  int support = 0;
  double cost = std::numeric_limits<double>::infinity();
};

// Plane through three points, oriented up (against `down`); false when degenerate.
bool plane_through(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                   const Eigen::Vector3d& down, Plane* plane) {
  Eigen::Vector3d n = (b - a).cross(c - a);
  const double len = n.norm();
  if (!(len > 1e-12 * (b - a).squaredNorm())) return false;
  n /= len;
  if (n.dot(down) > 0) n = -n;
  *plane = {n, -n.dot(a)};
  return true;
}

double tilt_of(const Plane& p, const Eigen::Vector3d& down) {
  return std::acos(std::clamp(-p.normal.dot(down), -1.0, 1.0)) / kDeg;
}

// RANSAC for the best roughly horizontal plane, MSAC-scored (truncated quadratic), so
// among hypotheses of similar support the better-fitting one wins.
Hypothesis ransac_plane(const Points3d& points, const std::vector<int>& index, const Eigen::Vector3d& down,
                        double band, const GroundPlaneOptions& o) {
  std::mt19937_64 rng(o.seed);
  const std::uint64_t n = index.size();
  Hypothesis best;
  for (int it = 0; it < o.ransac_iterations; ++it) {
    // rng() % n rather than a std distribution: identical draws with any standard library.
    const int a = index[rng() % n], b = index[rng() % n], c = index[rng() % n];
    Hypothesis h;
    if (a == b || b == c || a == c || !plane_through(points[a], points[b], points[c], down, &h.plane)) continue;
    if (tilt_of(h.plane, down) > o.max_tilt_deg) continue;
    h.cost = 0;
    for (int i : index) {
      const double r = std::abs(h.plane.signed_distance(points[i]));
      h.support += r < band;
      h.cost += std::min(r, band) * std::min(r, band);
    }
    if (h.support >= o.min_inliers && h.cost < best.cost) best = h;
  }
  return best;
}

// Noise of the map points along the plane normal, from each point's nearest neighbour in
// the plane (1.4826 MAD of their height differences, over sqrt 2 for the pair): steps, box
// tops and ramps widen the global spread of heights but hardly the local one, so this is
// the triangulation noise, which sets the working band. Brute force on <= kMaxPoints.
double local_height_noise(const Points3d& points, const std::vector<int>& index, const Plane& p) {
  constexpr std::size_t kMaxPoints = 1500;
  const std::size_t stride = std::max<std::size_t>(1, (index.size() + kMaxPoints - 1) / kMaxPoints);
  const Eigen::Vector3d u = p.normal.unitOrthogonal(), v = p.normal.cross(u);
  std::vector<Eigen::Vector2d> xy;
  std::vector<double> h;
  for (std::size_t k = 0; k < index.size(); k += stride) {
    const Eigen::Vector3d& x = points[index[k]];
    xy.emplace_back(u.dot(x), v.dot(x));
    h.push_back(p.signed_distance(x));
  }
  std::vector<double> diff;
  for (std::size_t i = 0; i < xy.size(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    std::size_t nn = i;
    for (std::size_t j = 0; j < xy.size(); ++j) {
      const double d = (xy[i] - xy[j]).squaredNorm();
      if (j != i && d < best) {
        best = d;
        nn = j;
      }
    }
    if (nn != i) diff.push_back(std::abs(h[i] - h[nn]));
  }
  return 1.4826 * median(diff) / std::sqrt(2.0);
}

// The lower envelope: drops the points standing above others, i.e. those with at least
// kMinLower of their kNeighbours nearest candidates in the plane (horizontal neighbours)
// more than `gap` lower. The floor is the lowest surface: wall feet and box sides seen
// steeply from a nearby camera stand above floor points (or their own lower parts), floor
// points do not (their neighbours are floor too, lower only by noise). Brute force.
std::vector<int> lower_envelope(const Points3d& points, const std::vector<int>& index, const Plane& p, double gap) {
  constexpr std::size_t kNeighbours = 8, kMinLower = 3;
  const std::size_t n = index.size();
  if (n <= kNeighbours) return index;
  const Eigen::Vector3d u = p.normal.unitOrthogonal(), v = p.normal.cross(u);
  std::vector<Eigen::Vector2d> xy;
  std::vector<double> h;
  for (int i : index) {
    xy.emplace_back(u.dot(points[i]), v.dot(points[i]));
    h.push_back(p.signed_distance(points[i]));
  }
  std::vector<int> out;
  std::vector<std::pair<double, std::size_t>> d(n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < n; ++j) d[j] = {(xy[j] - xy[i]).squaredNorm(), j};
    std::nth_element(d.begin(), d.begin() + kNeighbours, d.end());  // d[0..k]: i itself and k neighbours
    std::size_t lower = 0;
    for (std::size_t j = 0; j <= kNeighbours; ++j) lower += h[d[j].second] < h[i] - gap;
    if (lower < kMinLower) out.push_back(index[i]);
  }
  return out;
}

// Floor level candidates: the local maxima of the density of `h` (heights along the up
// axis; Gaussian kernel, bandwidth `w`) with at least `min_share` of the highest maximum's
// density, lowest first. Box tops and tables make peaks above the floor, wall feet a
// diffuse background; the noise tail below the floor is no peak, so a noisy floor is found
// at its centre, not at its bottom edge.
std::vector<double> dominant_levels(const std::vector<double>& h, double w, double min_share) {
  const auto [lo, hi] = std::minmax_element(h.begin(), h.end());
  const double step = w / 4;
  const int n = std::min(4000, static_cast<int>(std::ceil((*hi - *lo) / step)) + 1);
  std::vector<double> density(n, 0.0);
  for (int g = 0; g < n; ++g) {
    const double x = *lo + g * step;
    for (double d : h) density[g] += std::exp(-0.5 * (d - x) * (d - x) / (w * w));
  }
  const double peak = *std::max_element(density.begin(), density.end());
  std::vector<double> out;
  for (int g = 0; g < n; ++g) {
    const bool left = g == 0 || density[g] >= density[g - 1];
    const bool right = g == n - 1 || density[g] > density[g + 1];
    if (left && right && density[g] >= min_share * peak) out.push_back(*lo + g * step);
  }
  return out;
}

// Total least squares plane through the points (smallest principal axis), oriented up.
bool fit_plane(const Points3d& points, const std::vector<int>& index, const Eigen::Vector3d& down, Plane* plane) {
  if (index.size() < 3) return false;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i : index) mean += points[i];
  mean /= static_cast<double>(index.size());
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i : index) cov += (points[i] - mean) * (points[i] - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  if (eig.info() != Eigen::Success) return false;
  Eigen::Vector3d n = eig.eigenvectors().col(0);  // eigenvalues ascending
  if (n.dot(down) > 0) n = -n;
  *plane = {n, -n.dot(mean)};
  return n.allFinite();
}

std::vector<int> within(const Points3d& points, const std::vector<int>& index, const Plane& p, double band) {
  std::vector<int> out;
  for (int i : index)
    if (std::abs(p.signed_distance(points[i])) < band) out.push_back(i);
  return out;
}

// Least-squares refits on the points within `band`, re-selecting them each time.
void refine(const Points3d& points, const std::vector<int>& index, double band, const Eigen::Vector3d& down,
            int iterations, Plane* plane) {
  for (int it = 0; it < iterations; ++it) {
    Plane refined;
    if (!fit_plane(points, within(points, index, *plane, band), down, &refined)) return;
    *plane = refined;
  }
}

// RANSAC + least squares on the slab around `level`; fills out->plane, band, inliers and
// tilt_deg. Returns why it failed, empty on success.
std::string fit_at_level(const Points3d& points, const std::vector<int>& floor_cand, const Plane& level, double w,
                         const GroundPlaneOptions& o, GroundPlaneEstimate* out) {
  const std::vector<int> slab = within(points, floor_cand, level, 2 * w);
  const Hypothesis best = ransac_plane(points, slab, out->mean_down, w, o);
  if (best.support == 0)
    return "no plane within " + fmt(o.max_tilt_deg) + " deg of level with >= " + std::to_string(o.min_inliers) +
           " inliers among the " + std::to_string(slab.size()) + " points at the lowest level below the cameras";
  out->plane = best.plane;
  refine(points, floor_cand, w, out->mean_down, o.refine_iterations, &out->plane);
  out->band = w;
  out->inliers = within(points, floor_cand, out->plane, w);
  out->tilt_deg = tilt_of(out->plane, out->mean_down);
  if (static_cast<int>(out->inliers.size()) < o.min_inliers)
    return "the refined floor plane keeps only " + std::to_string(out->inliers.size()) + " inliers (need " +
           std::to_string(o.min_inliers) + ")";
  if (out->tilt_deg > o.max_tilt_deg)
    return "the refined floor normal is tilted " + fmt(out->tilt_deg) + " deg from the mean camera down axis (max " +
           fmt(o.max_tilt_deg) + ")";
  return "";
}

}  // namespace

void GroundPlaneOptions::check() const {
  auto bad = [](const std::string& field, const std::string& why) {
    throw InputError("GroundPlaneOptions", 0, field + " " + why);
  };
  if (!(min_depression_deg > 0 && min_depression_deg < 90)) bad("min_depression_deg", "must be in (0, 90)");
  if (!(max_distance_factor >= 1)) bad("max_distance_factor", "must be >= 1");
  if (min_candidates < 3) bad("min_candidates", "must be >= 3");
  if (max_candidates < min_candidates) bad("max_candidates", "must be >= min_candidates");
  if (!(inlier_threshold > 0 && inlier_threshold < 1)) bad("inlier_threshold", "must be in (0, 1)");
  if (min_inliers < 3) bad("min_inliers", "must be >= 3");
  if (!(max_tilt_deg > 0 && max_tilt_deg < 90)) bad("max_tilt_deg", "must be in (0, 90)");
  if (!(min_down_agreement >= 0 && min_down_agreement <= 1)) bad("min_down_agreement", "must be in [0, 1]");
  if (!(lowest_plane_min_support > 0 && lowest_plane_min_support <= 1))
    bad("lowest_plane_min_support", "must be in (0, 1]");
  if (ransac_iterations < 1) bad("ransac_iterations", "must be >= 1");
  if (refine_iterations < 0) bad("refine_iterations", "must be >= 0");
}

void MetricScaleOptions::check() const {
  ground.check();
  if (!(max_height_spread > 0)) throw InputError("MetricScaleOptions", 0, "max_height_spread must be > 0");
}

Eigen::Vector3d mean_camera_down(const std::vector<Pose>& T_wc) {
  const Eigen::Vector3d sum = sum_of_down_axes(finite_poses(T_wc));
  const double len = sum.norm();
  return len > 1e-9 ? Eigen::Vector3d(sum / len) : Eigen::Vector3d::Zero();
}

Eigen::Quaterniond rotation_to_z_up(const Plane& floor) {
  return Eigen::Quaterniond::FromTwoVectors(floor.normal, Eigen::Vector3d::UnitZ());
}

std::vector<double> ground_plane_residuals(const Points3d& points, const Plane& plane) {
  std::vector<double> r;
  r.reserve(points.size());
  for (const auto& x : points) r.push_back(plane.signed_distance(x));
  return r;
}

GroundPlaneEstimate estimate_ground_plane(const Points3d& points, const std::vector<Pose>& T_wc_all,
                                          const GroundPlaneOptions& o) {
  o.check();
  GroundPlaneEstimate out;
  auto fail = [&](const std::string& why) {
    out.reason = why;
    return out;
  };
  const std::vector<Pose> T_wc = finite_poses(T_wc_all);
  if (T_wc.empty()) return fail("no keyframe with a finite pose");
  const Eigen::Vector3d sum = sum_of_down_axes(T_wc);
  const double agreement = sum.norm() / static_cast<double>(T_wc.size());
  if (agreement < o.min_down_agreement)
    return fail("the keyframes' down axes disagree (mean resultant " + fmt(agreement, 2) + " < " +
                fmt(o.min_down_agreement, 2) + "): cameras not mounted level, no floor direction");
  out.mean_down = sum.normalized();

  const Candidates cand = select_candidates(points, T_wc, out.mean_down, o);
  out.candidates = cand.index;
  if (static_cast<int>(cand.index.size()) < o.min_candidates)
    return fail("only " + std::to_string(cand.index.size()) + " finite map points more than " +
                fmt(o.min_depression_deg) + " deg below a keyframe's horizon (need " +
                std::to_string(o.min_candidates) + ")");
  if (!(cand.rough_height > 0)) return fail("the candidate points are not below the cameras");
  const double band0 = o.inlier_threshold * cand.rough_height;

  // 1. Floor level along the cameras' up axis (heights relative to their mean centre). The
  // band is the inlier threshold, or the map's noise where that is larger.
  const Eigen::Vector3d up = -out.mean_down;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Pose& T : T_wc) centre += T.t / static_cast<double>(T_wc.size());
  const Plane level{up, -up.dot(centre)};
  // Walls and box sides out first (they inflate the noise estimate, so twice).
  std::vector<int> floor_cand = cand.index;
  for (int round = 0; round < 2; ++round) {
    const double noise = std::max(band0, local_height_noise(points, floor_cand, level));
    floor_cand = lower_envelope(points, floor_cand, level, 2 * noise);
  }
  const double w = std::max(band0, local_height_noise(points, floor_cand, level));
  std::vector<double> h;
  for (int i : floor_cand)  // far outliers would only stretch the density grid
    h.push_back(std::clamp(level.signed_distance(points[i]), -4 * cand.rough_height, cand.rough_height));

  // 2. The plane through the lowest level that holds one: RANSAC on the slab around the
  // level (walls and box sides leave only their feet in it), then least squares. A level
  // without a level plane (a few points of a stair step below a landing, a ramp) is skipped.
  const std::vector<double> levels = dominant_levels(h, w, o.lowest_plane_min_support);
  std::string first_failure;
  for (double floor_h : levels) {
    Plane at_level = level;
    at_level.offset -= floor_h;
    const std::string why = fit_at_level(points, floor_cand, at_level, w, o, &out);
    if (std::getenv("ODGS_SLAM_DEBUG"))
      std::fprintf(stderr, "[ground] %zu candidates, %zu on the lower envelope, band %.4f -> %.4f, level %.4f: %s\n",
                   cand.index.size(), floor_cand.size(), band0, w, floor_h, why.empty() ? "ok" : why.c_str());
    if (why.empty()) {
      out.ok = true;
      return out;
    }
    if (first_failure.empty()) first_failure = why;
  }
  return fail(first_failure + (levels.size() > 1 ? " (nor at " + std::to_string(levels.size() - 1) +
                                                       " higher density peaks)"
                                                 : ""));
}

MetricScaleEstimate estimate_metric_scale(const Points3d& points, const std::vector<Pose>& T_wc_all,
                                          double camera_height, const MetricScaleOptions& o) {
  o.check();
  if (!(std::isfinite(camera_height) && camera_height > 0))
    throw InputError("metric scale", 0, "camera_height must be a finite number > 0 (metres), got " +
                                            std::to_string(camera_height));
  MetricScaleEstimate out;
  const std::vector<Pose> T_wc = finite_poses(T_wc_all);
  out.num_cameras = static_cast<int>(T_wc.size());
  const GroundPlaneEstimate g = estimate_ground_plane(points, T_wc, o.ground);
  out.num_candidates = static_cast<int>(g.candidates.size());
  out.num_inliers = static_cast<int>(g.inliers.size());
  out.plane = g.plane;
  out.tilt_deg = g.tilt_deg;
  if (!g.ok) {
    out.reason = "no floor plane: " + g.reason;
    return out;
  }
  std::vector<double> h;
  int below = 0;
  for (const Pose& T : T_wc) {
    h.push_back(g.plane.signed_distance(T.t));
    below += h.back() <= 0;
  }
  if (below > 0) {
    out.reason = "cameras on both sides of the floor plane: " + std::to_string(below) + " of " +
                 std::to_string(T_wc.size()) + " keyframe centres on or below it";
    return out;
  }
  out.camera_height_map = median(h);
  double mean = 0, var = 0;
  for (double x : h) mean += x / h.size();
  for (double x : h) var += (x - mean) * (x - mean) / h.size();
  out.height_spread = std::sqrt(var) / out.camera_height_map;
  if (out.height_spread > o.max_height_spread) {
    out.reason = "keyframe heights above the floor plane vary by " + fmt(100 * out.height_spread) + " % (max " +
                 fmt(100 * o.max_height_spread) + " %): not a camera at a fixed height over this plane";
    return out;
  }
  out.scale = camera_height / out.camera_height_map;
  out.ok = true;
  return out;
}

}  // namespace odgs::slam
