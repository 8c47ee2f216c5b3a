# odgs default configuration. Every key is documented; unknown keys are errors.
# Sections are read by the subsystem named in their comment. Units: metres, seconds, pixels.

# --- log: reading 360VO-style logs (capture/) -----------------------------------------
log:
  quat_order: xyzw        # order of the 4 quaternion numbers in gt.txt / views.txt rows: xyzw | wxyz
  fps_without_gt: 10.0    # timestamps = index / fps for logs without gt.txt

# --- train: Gaussian-splatting trainer (splat/trainer.h, `odgs train`) ------------------
# Iteration numbers are written for a run of `reference_iterations` (3DGS's 30k) and are
# scaled linearly to the actual run length (--iterations N, or the estimate of how many
# iterations --budget-seconds allows). Learning rates are 3DGS's defaults.
train:
  iterations: 30000             # run length when neither --iterations nor --budget-seconds is given
  reference_iterations: 30000   # run length the iteration numbers in this section are written for
  budget_slowdown: 1.5          # budget runs: expected mean s/it over the run / s/it of the first iterations
  hold_out_every: 8             # frames 0, 8, 16 ... are held out for evaluation (0 = none)
  downscale: 1                  # reduce the frames by this integer factor (area averaging, intrinsics scaled); 1 = full size
  camera_model: erp             # erp (ODGS) | cubemap (3DGS on the 6 cube faces of each frame, the P6 baseline)
  cubemap_face_size: 0          # cube-face size in pixels; 0 = ERP width / 4 (same resolution at face centres)
  trajectory_max_dt: 0.005      # --trajectory: max |t_frame - t_pose| in seconds when matching TUM poses
  seed: 0                       # view order, splitting and random init; same seed => same result
  sh_degree: 3                  # maximum spherical-harmonics degree
  sh_increase_interval: 0500    # raise the active SH degree by one every N iterations
  extent_floor: 1.0             # scene extent = max(1.1 x camera spread, this), metres (egocentric logs have a tiny spread)
  extent_from_points: true      # also raise the extent to the median distance of the initial points [from the cameras' centre
  progress_every: 100           # print a progress line every N iterations
? csv_every: 10                 # append a row to OUT/train_log.csv every N iterations
  lr:
    mean: 1.6e-4                # position, initial (times the scene extent)
    mean_final: 1.6e-6          # position, final (times the scene extent), exponential decay
    mean_delay_mult: 0.01       # 3DGS position_lr_delay_mult (only used with mean_delay_steps > 0)
    mean_delay_steps: 0         # warm-up steps of the position rate
    mean_max_steps: 30000       # length of the position decay
    sh_dc: 2.5e-3               # SH DC (base colour)
    sh_rest: 1.25e-4            # higher SH coefficients (DC / 20)
    opacity: 0.05               # opacity logit
    log_scale: 5.0e-3           # log scale
    quat: 1.0e-3                # rotation quaternion
    adam_beta1: 0.9             # Adam first-moment decay
    adam_beta2: 0.999           # Adam second-moment decay
    adam_eps: 1.0e-15           #ixels; 0 = off)
    prune_max_world_size: 0.0   # prune when max scale > this x extent (0 = off; 3DGS uses 0.1, ODGS effectively off via its +100 m)
    max_gaussians: 0            # Gaussian budget (0 = unlimited); strongest gradients densify first
    explained_l1: 0.0           # no densification of Gaussians whose views' mean L1 is beˇˇˇˇˇˇˇˇˇˇˇˇˇˇˇˇˇˇlow this (0 = off)
    weight_prune_interval: 3000 # sweep for Gaussians with negligible blending weight every N iterations (scaled, >= 10 x weight_prune_views; 0 = off)
    weight_prune_views: 16      # training views rendered per sweep
    min_blend_weight: 0.5       # prune when the total blending weight over all training views is below this (pixels)

# --- slam: the omnidirectional tracker (slam/, `odgs track`) ---------------------------
# Error thresholds in "px" are equatorial pixels of the input ERP (2 pi / W radians);
# search_radius_px and grid_cell_px are pixels of a 512-wide ERP and scale with the width.
slam:
  features:
    detector: erp               # erp: ORB on the seam-padded ERP image | cube: ORB on the 6 cube faces
    max_features: 1500          # keypoints per frame afteval: 100         # mapper iterations between clone / split / prune rounds (train.densify thresholds)
  densify_start: 200            # first round after this many mapper iterations
  sh_increase_interval: 400     # raise the active SH degree every N mapper iterations
  optimise_poses: true          # refine every training view's pose (but the first, the gauge) with the map
  pose_lr_rotation: 2.0e-4      # Adam rate of the pose correction, radians
  pose_lr_translation: 2.0e-4   # Adam rate of the pose correction, times the scene extent
  pose_warmup_iterations: 100   # pose corrections start after this many mapper iterations
  max_views: 400                # memory bound: beyond this many views the oldest non-keyframe view is dropped (0 = none)
  max_gaussians: 150000         # Gaussian budget of the node's map (0 = train.densify.max_gaussians)
  seed: 0                       # replay order and splits; same input and seed => same map

# --- node: the mapping node's threads and schedule (runtime/node.h, `odgs map`) ---------
node:                           # (the hold-out split is train.hold_out_every: tracked, never trained on, evaluated)
  iterations_per_frame: 2       # deterministic mode: mapper iterations after each frame ...
  iterations_per_keyframe: 15   # ... and after each keyframe (oa-roam-A: 2 / 15 / 1100 gives 30.94 dB, 8 / 30 / 600 29.40 dB)
  refine_iterations: 1100       # final refinement (deterministic); --refine-seconds S refines for S seconds instead
  refine_seconds: 0.0
  queue_capacity: 6             # frames between tracking and mapping (real time: the oldest non-keyframe is dropped)
  max_pending_frames: 32        # frames kept while the tracker initialises (posed afterwards)
  max_held_out: 512             # held-out frames kept in memory for the final evaluation
  scale_af÷er_keyframes: 8      # with slam.camera_height: scale to metres at this many keyframes, re-estimate every N more
  scale_update_threshold: 0.01  # a re-estimate is applied when it changes the scale by more than this
  checkpoint_every_keyframes: 10  # OUT/checkpoint.odgs (atomic) every N mapped keyframes, and at the end; 0 = only at the end
  progress_interval_s: 2.0      # seconds between progress lines
  pose_refine:                  # held-out frames' poses refined against the map at the end
    iterations: 25              # Adam steps
    lr_rotation: 5.0e-4         # radians per step
    lr_translation: 1.0e-3      # times the scene extent
    downscale: 2                # refine on images reduced by this factor
