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
  sh_increase_interval: 1000    # raise the active SH degree by one every N iterations
  extent_floor: 1.0             # scene extent = max(1.1 x camera spread, this), metres (egocentric logs have a tiny spread)
  extent_from_points: true      # also raise the extent to the median distance of the initial points from the cameras' centre
  progress_every: 100           # print a progress line every N iterations
  csv_every: 10                 # append a row to OUT/train_log.csv every N iterations
  lr:
    mean: 1.6e-4                # position, initial (times the scene extent)
    mean_final: 1.6e-6          # position, final (times the scene extent), exponential decay
    mean_delay_mult: 0.01       # 3DGS position_lr_delay_mult (only used with mean_delay_steps > 0)
    mean_delay_steps: 0         # warm-up steps of the position rate
    mean_max_steps: 30000       # length of the position decay
    mean_per_range: false       # each Gaussian's position rate x max(1, its range from the fitted view / the extent),
                                # as the mapper's mean_lr_per_range (README, trainer results)
    sh_dc: 2.5e-3               # SH DC (base colour)
    sh_rest: 1.25e-4            # higher SH coefficients (DC / 20)
    opacity: 0.05               # opacity logit
    log_scale: 5.0e-3           # log scale
    quat: 1.0e-3                # rotation quaternion
    adam_beta1: 0.9             # Adam first-moment decay
    adam_beta2: 0.999           # Adam second-moment decay
    adam_eps: 1.0e-15           # Adam epsilon (3DGS)
  loss:
    ssim_lambda: 0.2            # loss = (1 - l) L1 + l (1 - SSIM), 11x11 Gaussian window, sigma 1.5
    cos_latitude_weighting: false  # weight pixels by cos(latitude) (neither ODGS nor OmniGS train with it)
    mask_top_fraction: 0.0      # ignore rays in the top fraction of the sphere (ERP rows from the top)
    mask_bottom_fraction: 0.0   # ignore the bottom fraction (a robot's own body; 360Roam uses 0.063)
    depth_weight: 0.0           # sparse range term on views that carry range samples (the mapping node's
                                # keyframes: the front end's points; odgs train with --init a point cloud: the
                                # cloud's points each view sees, train.range_samples): weight x mean |D/A - r| / r;
                                # 0 = off. Off: from the initial cloud at 1.0 (depth_densifies false) oa-ego-A's far hall
                                # is fixed in every run but its floor and PSNR vary by seed (-0.6 to +0.05 dB), and
                                # oa-roam-A (a cloud 29 % occluded in its views) loses 3.4 dB, 1.4 with
                                # depth_hidden_margin 0.1; in the node it costs 0.7-0.9 dB (README "Range samples
                                # from the initial cloud")
    depth_min_alpha: 0.5        # ... only at samples whose pixel reaches this alpha
    depth_per_layer: false      # false: on the ray's expected range D/A; true: the blend-weighted RMS relative error
                                # of the ray's layers (each layer pulled to the sample, not only their mean)
    depth_densifies: true       # false: densification statistics from the photometric gradients only (a second
                                # backward on views with samples), so the range term does not also grow the model
    depth_hidden_margin: 0.0    # skip a sample (that iteration) whose range exceeds (1 + margin) x the rendered range:
                                # it lies behind what the map shows in that view (0 = use every sample)
    opacity_weight: 0.0         # opacity sparsity: + weight x sum of the seen Gaussians' opacities / pixels (0 = off)
    distortion_weight: 0.0      # depth distortion: + weight x mean alpha^2 x relative range variance along each ray (0 = off).
                                # Off: 0.5 took oa-ego-A's floor error below -30 deg from 35 to 79 % (3000 iterations;
                                # README "Depth distortion")
  render:
    backend: auto               # rasterizer: auto (cuda when built and a GPU answers, else cpu) | cpu | cuda
    near: 0.2                   # cull Gaussians closer than this radial distance, metres
    background: [0.0, 0.0, 0.0] # RGB in [0, 1]
    threads: 0                  # rasterizer threads; 0 = all cores
    deterministic_backward: false # cuda only: gradients summed in a fixed order (the same bits every run, slower);
                                # false = atomicAdd (last bits vary run to run). The cpu backend is always deterministic
    eval_dilation: centre       # evaluation / perspective renders: low-pass filter matched to the training pixels.
                                # plain = 0.3 px^2 of the render camera; centre = one scale factor matched at the
                                # image centres (splat matched_dilation); per_gaussian = for pinhole renders of an
                                # ERP-trained model, the ERP pixel filter at each Gaussian's direction and latitude
                                # mapped into the view (other camera pairs: centre). Measured on the 10-min ODGS maps:
                                # per_gaussian vs centre +0.23 / +0.02 dB perspective PSNR but -0.015 / -0.026 SSIM
                                # (oa-ego-A / oa-roam-A), so centre stays the default
    pinhole_via_erp: 0.0        # evaluation renders of pinhole views: 0 = each Gaussian's pinhole projection; s > 0 = through
                                # the ERP projection the model was fitted with, at s x the view's pixels per radian, resampled.
                                # 2 on 60k-90k maps: +2.1 to +2.5 dB perspective PSNR; uncapped +0.2 / +0.3 dB, -0.02 SSIM;
                                # ~4x the evaluation time (README "Perspective views through the ERP projection")
  init:
    knn: 3                      # initial scale = RMS distance to the k nearest points
    opacity: 0.1                # initial alpha
    min_scale: 1.0e-7           # floor of the initial scale, metres
    max_scale: 0.0              # cap of the initial scale, metres (0 = none)
    random_points: 20000        # without --init: random points in the cameras' box padded by random_padding
    random_padding: 2.0         # metres added on every side of the camera bounding box
  densify:
    start_iteration: 500        # first clone/split
    stop_iteration: 15000       # last clone/split (statistics stop accumulating)
    interval: 100               # iterations between clone/split/prune rounds
    min_interval: 50            # the scaled interval never drops below this (new Gaussians need time to settle)
    opacity_reset_interval: 3000  # reset alpha to min(alpha, reset_opacity) every N iterations (0 = never)
    min_opacity_reset_interval: 500  # the scaled reset interval never drops below this (opacity needs time to recover)
    reset_opacity: 0.01         # alpha after a reset
    grad_threshold_min: 1.0e-4  # tau_min: ODGS latitude-aware threshold at the equator (NDC-scaled mean2D gradient)
    grad_threshold_max: 2.0e-4  # tau_max: threshold at the poles, tau = tau_min + (1 - cos lat)(tau_max - tau_min)
    grad_threshold_pinhole: 2.0e-4  # 3DGS's constant threshold for pinhole / cube-face training views
    percent_dense: 0.01         # clone if max scale <= percent_dense x extent, else split
    split_count: 2              # children per split
    prune_min_opacity: 0.005    # prune below this alpha
    big_prune_after: 3000       # screen/world size pruning only after this iteration
    prune_max_screen_radius: 20.0  # screen-size rule: Gaussians whose max radius on the view sphere exceeds this are split or
                                # pruned (pixels at the equator's scale: in ERP pixels a Gaussian near a pole is sec(lat) wider
                                # than its angle; 0 = off)
    split_screen_large: true    # split those Gaussians instead of pruning them (ahead of the gradient candidates, larger first).
                                # 10 minutes without a budget: oa-ego-A 36.13 -> 38.89 dB held-out, floor below -30 deg
                                # 17.8 -> 1.0 %; oa-roam-A 36.63 -> 36.61 dB (README "Why budgeted maps lose perspective views")
    screen_rule_with_budget: false  # also apply that rule (split, or prune) under a Gaussian budget (max_gaussians,
                                # node.max_gaussians). Off: a budget forces larger Gaussians and cannot regrow what a prune
                                # removes (README "Screen-size prune"); the split under a budget wins at 75k on oa-ego-A
                                # (+1.5 dB) and loses at 20k and on oa-roam-A (-0.1 to -1.0 dB)
    screen_radius_from_budget: false  # with screen_rule_with_budget: the rule's radius is prune_max_screen_radius x
                                # max(1, sqrt(pixels of a training view / max_gaussians)), large for the budget. 10 minutes,
                                # 20k-100k: oa-ego-A +0.0 to +1.6 dB held-out, oa-roam-A -0.35 to -0.76 dB (README, trainer section)
    screen_error_ratio: 0.0     # error gate of the screen-size rule: a view counts a Gaussian as large only where the mean error in
                                # the box of its footprint is >= this x the view's mean error (0 = off: every view counts). 1.0 at
                                # 90k / 75k, 4000 its: +0.09 / +0.22 dB held-out, -0.25 / -0.30 dB perspective (README "An error gate")
    prune_max_world_size: 0.0   # prune when max scale > this x extent (0 = off; 3DGS uses 0.1, ODGS effectively off via its +100 m)
    size_bound: 10.0            # remove a Gaussian larger than this x extent, every interval for the whole run (also after
                                # stop_iteration; 0 = off): log-scales otherwise grow without bound into backgrounds (README "Size bound")
    max_gaussians: 0            # Gaussian budget (0 = unlimited); strongest gradients densify first
    growth_fraction: 0.5        # with a budget, its cap grows linearly to max_gaussians over this share of the densification window
                                # (0 = all at once). 10 minutes at 20k, after the screen-prune change: +0.25 / +0.39 dB held-out
                                # (oa-ego-A 34.87, oa-roam-A 32.87 dB; README "10-minute runs of today's defaults")
    split_by_exchange: true     # at the budget, a split left out replaces the least opaque non-candidate Gaussian when that one is
                                # less opaque than the split parent (a split is net +1). 10 minutes: +0.45 / +0.57 dB held-out at 20k,
                                # +0.9 dB at 75k (oa-ego-A / oa-roam-A); node on oa-roam-A +0.27 dB (README "Split by exchange")
    growth_stop_gain: 0.0       # automatic end of growth: stop growing once a doubling of the Gaussians bought less than this
                                # training-loss reduction (loss units, ~ mean |error|) over the last growth_stop_rounds rounds (0 = off).
                                # Off: 0.03 gives oa-ego-A 58k Gaussians instead of 223k for -1.1 dB held-out and a broken floor
                                # (4000 iterations; README "Automatic end of growth")
    growth_stop_rounds: 5       # ... over this many densification rounds, after as many settling ones (>= 2; restarted at an opacity reset)
    explained_l1: 0.0           # no densification of Gaussians whose views' mean L1 is below this (0 = off)
    weight_prune_interval: 3000 # sweep for Gaussians with negligible blending weight every N iterations (scaled, >= 10 x weight_prune_views; 0 = off)
    weight_prune_views: 16      # training views rendered per sweep
    min_blend_weight: 0.5       # prune when the total blending weight over all training views is below this (pixels)
  floor:
    fit: false                  # fit the floor plane to the initial point cloud under the training cameras and keep the
                                # Gaussians above it (the node's floor bound). Off: on oa-roam-A (3000 iterations) it
                                # takes the floor's expected-depth error below -30 deg from 18.7 to 2.1 % (median depth
                                # 2.25 -> 1.62 %) but costs 1.4 dB held-out; oa-ego-A's floor has several levels and
                                # its cloud gives no plane (README "Floor bound in odgs train")
    tolerance: 0.25             # after every densification round, move Gaussians more than this x the nearest view's
                                # height under the floor onto it, along that view's ray
    reach: 1.0                  # ... only within this many view heights of a view, along the floor (0 = everywhere)
  range_samples:                # with train.loss.depth_weight > 0 and --init a point cloud: each training view carries
                                # the cloud's points it sees as range samples of the sparse range term
    surfel_scale: 1.0           # visibility against the cloud: each point is a disc of this x its neighbour spacing
    max_surfel_deg: 10.0        # ... (at most this angle wide); a point further than (1 + occlusion_margin) x the far
    occlusion_margin: 0.1       # ... edge of a disc over its pixel is hidden
    map_margin: 0.25            # visibility against the map: dropped when further than (1 + this) x the rendered median range
    min_range: 0.2              # nearer points are not samples (map units)
    map_check_iteration: 0      # check the samples against the map at this iteration (of reference_iterations, scaled); 0 = never
  exposure:
    optimise: false             # per-view exposure (a gain per channel, refitted to the map at every iteration on the view; the
                                # map's colours are the views' mean exposure), for cameras with auto exposure / white balance;
                                # held-out frames get theirs fitted against the map at their poses, perspective views their
                                # frame's (README "Per-view exposure"). Off: the logs here have a fixed exposure. The node's
                                # switch is mapper.optimise_exposure
    min_alpha: 0.95             # a view's gains are fitted over the pixels where the map's alpha reaches this
    fit_step: 0.3               # a refit moves the view's log gains this fraction of the way to the new fit (the node too):
                                # an exact refit (1) let oa-ego-A's views and map chase each other after an opacity reset
                                # (README "Per-view exposure")
    start_iteration: 0          # odgs train fits no gains before this iteration (of reference_iterations, scaled)

# --- slam: the omnidirectional tracker (slam/, `odgs track`) ---------------------------
# Error thresholds in "px" are equatorial pixels of the input ERP (2 pi / W radians);
# search_radius_px and grid_cell_px are pixels of a 512-wide ERP and scale with the width.
slam:
  features:
    detector: erp               # erp: ORB on the seam-padded ERP image | cube: ORB on the 6 cube faces
    max_features: 1500          # keypoints per frame after grid bucketing
    fast_threshold: 12          # FAST corner threshold (grey levels)
    pyramid_levels: 4           # ORB pyramid levels
    scale_factor: 1.2           # ORB pyramid scale step
    grid_cell_px: 16            # bucketing cell side (px at 512 wide) so features cover the sphere
    max_abs_lat_deg: 70         # no features beyond this latitude (ERP stretch > 2.9x near the poles)
    mask_top_fraction: 0.0      # mask rows [0, f*H) (robot body / mount above the camera)
    mask_bottom_fraction: 0.0   # mask rows [(1-f)*H, H) (robot body below the camera)
  camera_height: 0.0            # camera height above the floor in metres (fixed mount); odgs map scales the map to
                                # metres with it (floor plane fitted to the points below the cameras); 0 = unknown:
                                # the scale stays arbitrary and the report says so
  min_features: 60              # a frame with fewer features gets no pose (lost / still initialising)
  ransac_px: 1.0                # RANSAC inlier angle for the 5-point / rotation-only models (P3P uses 2x)
  search_radius_px: 12          # projection-matching window around the predicted position (wraps in u)
  max_descriptor_distance: 64   # ORB Hamming distance cap (of 256 bits)
  match_ratio: 0.85             # Lowe ratio: best < ratio x second best
  init_min_matches: 80          # fewer matches to the initial reference: restart from this frame
  init_min_points: 60           # initialise only with this many triangulated points ...
  init_min_parallax_deg: 1.5    # ... whose median parallax exceeds this (no init on pure rotation)
  init_rotation_inlier_ratio: 0.9  # wait while a rotation-only model explains this share of the 5-point inliers
  min_tracked_points: 30        # fewer inliers after pose refinement: tracking failed
  local_keyframes: 10           # covisible keyframes whose points form the local map
  keyframe_max_interval: 8      # new keyframe at least every N frames
  keyframe_track_ratio: 0.5     # ... or when tracked points drop below this share of the reference keyframe's
  keyframe_min_parallax_deg: 6.0  # ... or when baseline / median point distance to the last keyframe exceeds this
  triangulation_min_parallax_deg: 1.0  # new points need this parallax between the two rays
  triangulation_neighbours: 5   # covisible keyframes matched against a new keyframe
  ba_window: 6                  # free keyframes in the local bundle adjustment
  ba_iterations: 6              # Levenberg-Marquardt iterations per pass (two passes)
  ba_max_time_s: 0.0            # time cap per local BA pass, 0 = none (a cap trades determinism for latency)
  local_ba: true                # run the local bundle adjustment at each keyframe
  reloc_min_inliers: 30         # P3P inliers needed to relocalise a lost frame
  reloc_max_keyframes: 40       # keyframes tried when relocalising (most recent first)

# --- capture: live V4L2 cameras (capture/v4l2_capture.h, `odgs record`) ---------------------
capture:
  device: /dev/video0         # V4L2 node; prefer /dev/v4l/by-id/...-video-index0 (survives re-enumeration)
  pixel_format: MJPG          # fourcc asked for: MJPG (recorded byte for byte) | YUYV (recorded as PNG)
  width: 1280                 # requested frame size; the driver may adjust it (read back and reported)
  height: 720
  fps: 30.0                   # requested frame rate (0 = keep the driver's); confirmed with G_PARM
  buffers: 4                  # mmap buffers asked for; fewer granted is accepted
  poll_timeout_s: 1.0         # poll() waits max(this, 3 frame periods) before counting a timeout
  timeouts_before_restart: 3  # consecutive poll timeouts before STREAMOFF/STREAMON
  restarts_before_reopen: 2   # stream restarts without a frame before closing and reopening the device
  eio_before_restart: 5       # consecutive EIO from VIDIOC_DQBUF before a stream restart
  backoff_initial_s: 0.5      # reopen back-off after an unplug (ENODEV), doubling ...
  backoff_max_s: 5.0          # ... up to this
  reconnect_timeout_s: 0.0    # give up after this long without the device (0 = keep trying until stopped)
  reject_stale: true          # drop buffers stamped before STREAMON (drivers with monotonic stamps only)

# --- mapper: the incremental ODGS mapper (splat/mapper.h, `odgs map`) -------------------
# Insertion on keyframes adds Gaussians only where the map does not explain the image;
# optimisation replays older views by loss and staleness; view poses are refined through
# the rasterizer's pose gradient. The trainer's options (train:) apply to every step.
mapper:
  insert_spacing_deg: 2.109375  # sample spacing at the equator, degrees (3 px at 512 x 256, 6 at 1024); columns widen by
                                # 1/cos(lat): uniform on the sphere. oa-roam-A-1k: 28.26 -> 29.60 dB, depth 4.3 -> 2.1 % vs 3 px
  insert_max_alpha: 0.7         # a sample the map covers with less accumulated alpha is unexplained ...
  insert_min_error: 0.2         # ... or one whose mean absolute colour error exceeds this
  insert_opacity: 0.5           # alpha of inserted Gaussians
  insert_size_factor: 1.0       # sigma = factor x half the angular sample spacing x depth
  confident_alpha: 0.95         # where the map reaches this alpha its rendered depth places new Gaussians
  point_depth_max_angle_deg: 6.0  # elsewhere the front end's points within this angle give the depth ...
  point_depth_neighbours: 5     # ... the median range of the nearest N of them
  coarse_depth_max_angle_deg: 20.0  # textureless areas without a point that close: the points within this angle (0 = off)
  extrapolated_opacity: 0.03    # ... where those points lie all on one side of the ray (past an edge: the sky above a wall)
                                # the guess goes in as a faint seed of this alpha (0 = not at all; 0.5 = as before). Real time
                                # oa-roam-A 28.4 -> 31.3 dB, deterministic 31.9 -> 32.3 / oa-ego-A 35.7 -> 35.9 (README)
  floor_bound: true             # with the front end's floor plane (fitted to its points under the cameras): no Gaussian
                                # is inserted beyond where its ray meets the floor; rays without other depth get that range
  floor_min_depression_deg: 5.0  # ... for rays at least this far below the floor's horizon
  floor_tolerance: 0.25         # Gaussians under the floor by more than this share of the nearest view's height are moved
                                # onto it along that view's ray (at every keyframe and after every densification round)
  floor_reach: 1.0              # both rules only within this many view heights of a view centre, along the floor (0 = everywhere;
                                # beyond, the floor may step down: README "Map geometry")
  max_insert_per_keyframe: 60000  # insertion cap per keyframe
  recent_views: 4               # the newest views ...
  recent_share: 0.5             # ... get this share of the iterations (the least-fitted of them first)
  staleness_iterations: 200     # older views are replayed with weight loss x (1 + iterations since fitted / this)
  mean_lr_factor: 4.0           # position learning rate while mapping = train.lr.mean x length x this (decays in refinement)
  mean_lr_per_range: true       # the length: false = the scene extent; true = the scene's depth (median range of the front end's
                                # points in the views), and each Gaussian's rate x max(1, its range from the fitted view / it).
                                # 1 / false -> 4 / true: oa-roam-A 32.26 -> 32.74 dB, depth 2.28 -> 2.06 %; oa-ego-A 35.95 -> 36.54,
                                # 2.90 -> 1.67 % (README "Position rate")
  densify_interval: 100         # mapper iterations between clone / split / prune rounds (train.densify thresholds)
  densify_start: 200            # first round after this many mapper iterations
  sh_increase_interval: 400     # raise the active SH degree every N mapper iterations
  optimise_poses: true          # refine every training view's pose (but the first, the gauge) with the map
  pose_lr_rotation: 2.0e-4      # Adam rate of the pose correction, radians
  pose_lr_translation: 2.0e-4   # Adam rate of the pose correction, times the scene extent
  pose_warmup_iterations: 100   # pose corrections start after this many mapper iterations
  optimise_exposure: false      # per-view exposure (a gain per channel, refitted to the map at each iteration on the view; the map's
                                # colours are the views' mean exposure), for cameras with auto exposure / white balance; held-out frames
                                # get theirs fitted against the map (README "Per-view exposure"). Off: the logs here have a
                                # fixed exposure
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
  scale_after_keyframes: 8      # with slam.camera_height: scale to metres at this many keyframes, re-estimate every N more
  scale_update_threshold: 0.01  # a re-estimate is applied when it changes the scale by more than this
  checkpoint_every_keyframes: 10  # OUT/checkpoint.odgs (atomic) every N mapped keyframes, and at the end; 0 = only at the end
  progress_interval_s: 2.0      # seconds between progress lines
  serve_port: -1                # render service while mapping (odgs serve --help): -1 off, 0 any free port; --serve [PORT]
  serve_bind: 127.0.0.1         # its address (loopback; anything else is reachable from the network); --bind ADDR
  serve_publish_interval_s: 1.0 # seconds between map snapshots handed to the service
  serve_render_threads: 1       # rasterizer threads per request (the other cores map)
  serve_nice: 10                # niceness (0..19) of the threads that answer requests: a busy service yields the cores to tracking
  serve_via_erp: 0.0            # pinhole requests without "via_erp": 0 = direct; 2 = through an ERP render (compact maps, README)
  pose_refine:                  # held-out frames' poses refined against the map at the end
    iterations: 25              # Adam steps
    lr_rotation: 5.0e-4         # radians per step
    lr_translation: 1.0e-3      # times the scene extent
    downscale: 2                # refine on images reduced by this factor
