#include <cmath>
#include <string>

#include "odgs/capture/error.h"
#include "odgs/slam/geometry.h"

namespace odgs::slam {

void RansacOptions::check() const {
  if (!(max_error_deg > 0 && max_error_deg < 45))
    throw InputError("RansacOptions", 0, "max_error_deg must be in (0, 45), got " + std::to_string(max_error_deg));
  if (max_iterations < 1) throw InputError("RansacOptions", 0, "max_iterations must be >= 1");
  if (!(probability > 0 && probability < 1)) throw InputError("RansacOptions", 0, "probability must be in (0, 1)");
  if (min_inliers < 3) throw InputError("RansacOptions", 0, "min_inliers must be >= 3");
}

void RelativePoseOptions::check() const { ransac.check(); }

void TriangulationOptions::check() const {
  if (!(min_parallax_deg >= 0 && min_parallax_deg < 90))
    throw InputError("TriangulationOptions", 0, "min_parallax_deg must be in [0, 90)");
  if (!(max_error_deg > 0)) throw InputError("TriangulationOptions", 0, "max_error_deg must be > 0");
}

}  // namespace odgs::slam
