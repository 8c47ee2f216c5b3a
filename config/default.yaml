# odgs default configuration. Every key is documented; unknown keys are errors.
# Sections are read by the subsystem named in their comment. Units: metres, seconds, pixels.

# --- log: reading 360VO-style logs (capture/) -----------------------------------------
log:
  quat_order: xyzw        # order of the 4 quaternion numbers in gt.txt / views.txt rows: xyzw | wxyz
  fps_without_gt: 10.0    # timestamps = index / fps for logs without gt.txt
