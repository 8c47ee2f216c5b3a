#pragma once
// Copy-on-publish hand-over of a map from its writer (the mapping thread, or `odgs serve`
// loading a file) to readers (render requests): publish() copies the model into a new
// immutable snapshot and swaps a pointer under a mutex; a reader keeps the snapshot it took
// alive for as long as it renders, so it never sees a half-updated map and the writer never
// waits for a render.
#include <Eigen/Core>

#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "odgs/splat/gaussian_model.h"

namespace odgs::runtime {

enum class MapScale { kUnknown, kMetric, kArbitrary };
const char* to_string(MapScale scale);

// Where the cameras behind a map were (camera centres, map frame): the viewer's top view.
struct CameraPath {
  std::vector<Eigen::Vector3d> frames;     // every view, in stream order
  std::vector<Eigen::Vector3d> keyframes;
};

struct MapSnapshot {
  splat::GaussianModel model;
  long long revision = 0;          // 1 for the first publish, +1 each time
  MapScale scale = MapScale::kUnknown;
  std::string source;              // the file or log it comes from
  long long iterations = 0;        // mapper iterations behind it (0 for a loaded file)
  bool final = false;              // the writer will not publish again (mapping ended)
  Eigen::Vector3d bounds_min = Eigen::Vector3d::Zero(), bounds_max = Eigen::Vector3d::Zero();  // of the finite means
  CameraPath path;
};

class MapPublisher {
 public:
  // Copies `model`; returns the new revision.
  long long publish(const splat::GaussianModel& model, MapScale scale, const std::string& source,
                    long long iterations = 0, bool final = false, CameraPath path = {});
  // Called with every new snapshot, on the writer's thread after the swap (a library user
  // forwarding maps, a test keeping every revision). Set before the first publish.
  using Observer = std::function<void(const std::shared_ptr<const MapSnapshot>&)>;
  void set_observer(Observer observer) { observer_ = std::move(observer); }
  // The latest snapshot, or null before the first publish.
  std::shared_ptr<const MapSnapshot> current() const;
  long long revision() const;

 private:
  mutable std::mutex mutex_;
  std::shared_ptr<const MapSnapshot> current_;
  long long revision_ = 0;
  Observer observer_;
};

}  // namespace odgs::runtime
