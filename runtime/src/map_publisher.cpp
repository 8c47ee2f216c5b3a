// Copy-on-publish map snapshots: see map_publisher.h.
#include "map_publisher.h"

#include <cmath>
#include <limits>

namespace odgs::runtime {

const char* to_string(MapScale scale) {
  switch (scale) {
    case MapScale::kMetric: return "metric";
    case MapScale::kArbitrary: return "arbitrary";
    case MapScale::kUnknown: break;
  }
  return "unknown";
}

long long MapPublisher::publish(const splat::GaussianModel& model, MapScale scale, const std::string& source,
                                long long iterations, bool final, CameraPath path) {
  // The copy and the bounds are made outside the lock: readers only wait for the swap.
  auto s = std::make_shared<MapSnapshot>();
  s->model = model;
  s->scale = scale;
  s->source = source;
  s->iterations = iterations;
  s->final = final;
  s->path = std::move(path);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (std::size_t i = 0; i < model.size(); ++i) {
    const Eigen::Vector3d x(model.mean[3 * i], model.mean[3 * i + 1], model.mean[3 * i + 2]);
    if (!x.allFinite()) continue;
    lo = lo.cwiseMin(x);
    hi = hi.cwiseMax(x);
  }
  if (lo.allFinite()) s->bounds_min = lo, s->bounds_max = hi;
  long long revision = 0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    s->revision = revision = ++revision_;
    current_ = s;
  }
  if (observer_) observer_(s);
  return revision;
}

std::shared_ptr<const MapSnapshot> MapPublisher::current() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return current_;
}

long long MapPublisher::revision() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return revision_;
}

}  // namespace odgs::runtime
