#pragma once
// Incremental ODGS mapper: a policy over the Trainer fed frame by frame by the front end.
// No threads of its own (the node runs it on its mapping thread).
//
//  * Views: every posed frame the node hands over becomes a training view; its pose is the
//    front end's pose composed with a photometric correction, T_wc = T_frontend * T_corr.
//    Front-end updates (local BA) move the view and keep the correction.
//  * Insertion ("only what the scene needs", on keyframes): the map is rendered at the
//    keyframe's pose; Gaussians are added only at pixels the map does not explain (low
//    accumulated alpha, or high colour error), sampled uniformly on the sphere, placed at a
//    depth from the map (where it is opaque) or interpolated over the sphere from the front
//    end's points, sized to the ERP pixel footprint at that depth and latitude. The
//    keyframe's new triangulated points seed Gaussians where the map is empty there.
//  * Optimisation: iterations go to the newest views and to a replay of older ones,
//    weighted by their last loss and by how long since they were fitted; densification and
//    pruning run on the mapper's own iteration count, within the Gaussian budget.
//  * Poses: every training view's correction (except the first, the gauge) is optimised
//    with the Gaussians through the rasterizer's pose gradient (Adam on se(3)).
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "odgs/capture/camera_model.h"
#include "odgs/capture/pose.h"
#include "odgs/splat/map_checkpoint.h"
#include "odgs/splat/pose_refine.h"
#include "odgs/splat/trainer.h"

namespace odgs::splat {

struct MapperOptions {
  // Insertion.
  // Candidate spacing at the equator, an angle, so that a keyframe is sampled alike at any
  // resolution (the stride in pixels is this over the pixel's angle, at least 1; columns widen by
  // 1/cos(lat)). 2.109375 deg = 3 px at 512 x 256; a pixel stride would sample a 1024-px log 4x as
  // densely and fill the budget by insertion (README "Extrapolated depths as faint seeds").
  double insert_spacing_deg = 2.109375;
  float insert_max_alpha = 0.7f;      // a pixel with less accumulated alpha is unexplained
  float insert_min_error = 0.2f;      // ... or one whose mean absolute colour error exceeds this
  float insert_opacity = 0.5f;        // alpha of inserted Gaussians
  float insert_size_factor = 1.0f;    // sigma = factor x the angular sample spacing x depth
  float confident_alpha = 0.95f;      // rendered depth is used where alpha reaches this
  double point_depth_max_angle_deg = 6.0;  // front-end points within this angle give a pixel its depth
  int point_depth_neighbours = 5;     // median range of the nearest N such points
  // Textureless areas (floors, ceilings) have no point that close: there the median range of
  // the points within this wider angle places the Gaussian (counted apart); 0 = off.
  double coarse_depth_max_angle_deg = 20.0;
  // A coarse depth interpolates when those points surround the ray (no half-plane through it
  // on the tangent plane holds them all: a textureless patch between textured edges). From
  // points all on one side it extrapolates past their edge: right where the surface goes on,
  // a floater where the ray passes an occluding edge (the sky above a wall top placed at the
  // wall's range covers the sky of every other view, and a map with few iterations per frame,
  // real time, never removes it). Such Gaussians go in as faint seeds with this alpha, which
  // the photometric fit grows where the images confirm them and prunes where not; 0 = not
  // inserted; insert_opacity = like any other (the behaviour before 2026-12-24).
  float extrapolated_opacity = 0.03f;
  // Floor bound (when the node hands over a floor plane, MapperFrame::floor_w): a ray more
  // than floor_min_depression_deg below the floor's horizon meets the floor at range t; no
  // inserted Gaussian goes farther than t along it (nothing is seen through the floor), and
  // rays with no other depth get t. Textureless floors have few points: the coarse
  // interpolation otherwise places floor Gaussians at the range of walls behind.
  bool floor_bound = true;
  double floor_min_depression_deg = 5.0;
  // ... and Gaussians already in the map (added before the floor was known, or grown by
  // densification) lying under the floor by more than this share of the nearest view's
  // height above it are moved onto the floor along the ray from that view's centre (their
  // size scaled with the range, so that view sees the same footprint). Checked at every
  // keyframe and after every densification round.
  double floor_tolerance = 0.25;
  // Both rules hold only where the floor is known to be: within floor_reach x a view's height
  // of that view's centre, measured along the floor (the disc around the path the robot has
  // stood on). Farther out the floor may step down (a lower room, a stairwell, a pit), and
  // a single plane would pull what lies below it up onto it; there the photometric fit and
  // the front end's points decide. 0 = no limit (the plane holds everywhere).
  double floor_reach = 1.0;
  std::size_t max_insert_per_keyframe = 60000;
  // Optimisation.
  int recent_views = 4;               // "newest" views
  float recent_share = 0.5f;          // share of iterations spent on them
  double staleness_iterations = 200;  // replay weight = loss x (1 + iterations since fitted / this)
  float mean_lr_factor = 4.0f;        // position rate while mapping = train.lr.mean x length x this
  // The length: false = the trainer's extent (camera spread, floored); true = the scene's
  // depth (splat::scene_depth of the views), and each Gaussian's rate also grows with its
  // range beyond it (FitPlan::mean_lr_reference).
  bool mean_lr_per_range = true;
  int densify_interval = 100;         // mapper iterations between densify / prune rounds
  int densify_start = 200;            // first round after this many mapper iterations
  int sh_increase_interval = 400;     // raise the active SH degree every N mapper iterations
  // Pose optimisation of the training views (photometric correction).
  bool optimise_poses = true;
  float pose_lr_rotation = 2e-4f;     // Adam rate, radians
  float pose_lr_translation = 2e-4f;  // Adam rate, times the extent
  int pose_warmup_iterations = 100;   // mapper iterations before pose corrections start
  // Per-view exposure (exposure.h): every view gets its own gain per channel, for cameras
  // whose auto exposure / white balance changes from frame to frame. Alternating with the
  // Gaussians' step: at every iteration on a view its gains are refitted to the map's render
  // there (fit_exposure where alpha >= confident_alpha: closed form; a gradient step lets the
  // map's own error leak into them, SSIM rewarding the contrast a blurred map lacks), then
  // the map steps through them. Gauge: a view's gain is its fit over the geometric mean of
  // every view's latest fit, so the map's colours are the views' mean exposure. A gauge that
  // only fixes one view leaves a common scale of the map and the other views' gains free
  // (each refit follows the map), and on oa-roam-A the map drifted 20 % brighter than its
  // frames at a fixed exposure. A keyframe's gains are fitted at insertion, so insertion
  // compares and colours in the map's radiometry. The fit and the gauge are the Trainer's
  // (TrainerOptions::exposure, min_alpha = confident_alpha): the same code as `odgs train`'s.
  bool optimise_exposure = false;
  // Memory bound of a long run: beyond this many views the oldest non-keyframe view goes
  // (keyframes stay; 0 = unbounded).
  std::size_t max_views = 400;
  // Gaussian budget of the map (insertion and densification); 0 = train.densify.max_gaussians.
  std::size_t max_gaussians = 150000;
  std::uint64_t seed = 0;
  void check() const;                 // throws InputError naming the field
};

// One frame handed to the mapper: its image, front-end pose and (for keyframes) the
// front end's map points it sees.
struct MapperFrame {
  std::string name;
  std::int64_t frame_index = 0;
  double timestamp = 0.0;
  std::shared_ptr<const CameraModel> camera;  // ERP
  std::vector<float> rgb;                     // H*W*3 float RGB
  Pose T_wc;                                  // front-end pose
  bool keyframe = false;
  std::vector<Eigen::Vector3d> points_w;      // points seen (keyframes)
  std::vector<Eigen::Vector3f> points_rgb;
  std::vector<std::uint8_t> points_new;       // 1 = triangulated at this keyframe (seeds Gaussians)
  // The front end's current floor plane, world frame and map units: n . x + d = 0 with
  // (n, d) = floor_w, n unit and pointing up (towards the cameras). Kept until the next.
  std::optional<Eigen::Vector4d> floor_w;
};

// What insertion did on one keyframe, by rule.
struct InsertStats {
  std::size_t candidates = 0;        // sphere samples looked at
  std::size_t unexplained = 0;       // low alpha or high error
  std::size_t from_map_depth = 0;    // added at the map's rendered depth
  std::size_t from_point_depth = 0;  // added at a depth interpolated from the front end's points
  std::size_t from_coarse_depth = 0; // ... from points farther away (coarse_depth_max_angle_deg)
  std::size_t coarse_extrapolated = 0;  // of those, from points all on one side (extrapolated_opacity)
  std::size_t no_depth = 0;          // unexplained but no depth available: not added
  std::size_t from_new_points = 0;   // seeded by new triangulated points
  std::size_t from_floor = 0;        // no other depth: placed where the ray meets the floor plane
  std::size_t floor_clamped = 0;     // a depth beyond the floor plane brought onto it (counted in its rule too)
  std::size_t budget_limited = 0;    // not added: max_insert_per_keyframe or the Gaussian budget
  std::size_t added() const { return from_map_depth + from_point_depth + from_coarse_depth + from_new_points + from_floor; }
  InsertStats& operator+=(const InsertStats& o);
};

struct MapperViewState {
  std::int64_t frame_index = 0;
  double timestamp = 0.0;
  Pose T_frontend;
  Pose T_correction;
  bool keyframe = false;
  double last_loss = 1.0;
  long long last_fitted = -1;
  int iterations = 0;
  std::array<double, 6> adam_m{}, adam_v{};
  int adam_t = 0;
  // The view's exposure (MapperOptions::optimise_exposure) is the trainer's: View::exposure,
  // View::exposure_fit, Trainer::mean_exposure_fit (the gauge).
};

class IncrementalMapper {
 public:
  IncrementalMapper(const MapperOptions& options, const TrainerOptions& trainer_options,
                    std::unique_ptr<Rasterizer> rasterizer);

  // Adds the frame as a training view (and inserts Gaussians when it is a keyframe or the
  // map is empty). Returns what insertion did.
  InsertStats add_frame(MapperFrame frame);
  // New front-end pose of a view (after local BA); the photometric correction is kept.
  void update_frontend_pose(std::int64_t frame_index, const Pose& T_wc);
  // Runs `iterations` optimisation steps over the views (newest-weighted replay).
  void optimise(int iterations);
  // Final refinement: `iterations` steps with the position rate decayed to train.lr.mean_final.
  void refine(int iterations, int done_before, int total);
  // Refines a pose (not a training view: held-out or dropped frames) against the map. With
  // MapperOptions::optimise_exposure and `exposure` given, the frame's exposure is fitted at
  // T_init and removed from the image for the refinement, then fitted again at the refined
  // pose into *exposure.
  Pose refine_pose(const CameraModel& camera, const std::vector<float>& rgb, const Pose& T_init,
                   const PoseRefineOptions& options, PoseRefineResult* result = nullptr, Exposure* exposure = nullptr);
  // The exposure of an image against the map rendered at T_wc (Trainer::fit_exposure_at over
  // the pixels where the map reaches confident_alpha); the identity when it cannot be told.
  Exposure fit_exposure_at(const CameraModel& camera, const std::vector<float>& rgb, const Pose& T_wc);
  // Restores a checkpointed state: model, views with their poses and optimisation state,
  // iteration count, and (when the file has it: MapCheckpoint::training) Adam's moments, the
  // densification statistics and the rngs, so a resumed run continues as the original would.
  // Older checkpoints without that state restart Adam at zero.
  void restore(const MapCheckpoint& checkpoint);
  // The state to checkpoint (views' images as BGR8: exact for 8-bit inputs).
  MapCheckpoint checkpoint() const;
  std::size_t views_removed() const { return views_removed_; }
  // Scales the map, views and front-end poses about the world origin.
  void apply_scale(double s);
  // Fixes the scene extent (learning rates, densification) instead of the cameras' spread.
  void set_extent(float extent) { trainer_.set_extent(extent); }
  // The length the position rate is measured in (MapperOptions::mean_lr_per_range), map units.
  float mean_lr_length() const;

  const GaussianModel& model() const { return trainer_.model(); }
  Trainer& trainer() { return trainer_; }
  const Trainer& trainer() const { return trainer_; }
  std::size_t num_views() const { return state_.size(); }
  const MapperViewState& view_state(std::size_t i) const { return state_[i]; }
  // Final pose of view i (front end x correction).
  Pose view_pose(std::size_t i) const { return trainer_.views()[i].T_wc; }
  long long iterations() const { return iterations_; }
  const InsertStats& total_inserted() const { return total_; }
  // The floor plane insertion is bounded by (MapperOptions::floor_bound), if any.
  const std::optional<Eigen::Vector4d>& floor_plane() const { return floor_w_; }
  // Gaussians moved onto the floor so far (MapperOptions::floor_tolerance).
  std::size_t floor_moved() const { return floor_moved_; }
  // Moves the Gaussians under the floor onto it (see floor_tolerance); returns how many.
  std::size_t move_gaussians_above_floor();
  // Whether a point on the floor plane is within MapperOptions::floor_reach of a view
  // centre (always true when floor_reach is 0). `extra_centre` counts as a view too.
  bool floor_within_reach(const Eigen::Vector3d& floor_point, const Eigen::Vector3d* extra_centre = nullptr) const;
  const MapperOptions& options() const { return options_; }

 private:
  // A new view's exposure: its prior (the view before it's) or, once fitted, its fit
  // relative to the gauge before it joins it.
  struct ViewExposure {
    Exposure exposure;
    std::optional<Exposure> fit;
  };
  // With MapperOptions::optimise_exposure the keyframe's exposure is fitted against the
  // map's render there (when it can be told: exposure->fit), else its prior is used.
  InsertStats insert(const MapperFrame& frame, ViewExposure* exposure);
  void seed_from_new_points(const MapperFrame& f, const float* image, const Exposure& exposure,
                            const RenderOutput* map_render, double spacing, std::size_t room, GaussianModel* add,
                            InsertStats* st) const;
  // A training view and its state; the view's pose is s.T_frontend * s.T_correction.
  void append_view(const std::string& name, std::shared_ptr<const CameraModel> camera, std::vector<float> rgb,
                   std::vector<Eigen::Vector3f> depth_points, const MapperViewState& s, const ViewExposure& exposure);
  void raise_sh_degree_on_schedule();
  int pick_view();
  void fit(int view, float mean_lr, bool accumulate);
  void update_pose(int view, const std::array<double, 6>& dL_dxi);
  void housekeeping();
  float mapping_mean_lr() const;
  void update_scene_depth() { scene_depth_ = scene_depth(trainer_.views()); }

  MapperOptions options_;
  Trainer trainer_;
  std::vector<MapperViewState> state_;
  std::mt19937_64 rng_;
  long long iterations_ = 0;
  InsertStats total_;
  std::size_t views_removed_ = 0;
  std::optional<Eigen::Vector4d> floor_w_;  // latest MapperFrame::floor_w (scaled with the map)
  float scene_depth_ = 0.0f;                // scene_depth(trainer_.views()), kept when the views change
  std::size_t floor_moved_ = 0;
};

}  // namespace odgs::splat
