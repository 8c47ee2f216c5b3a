# Dual-fisheye calibration preset for a Ricoh Theta S-like camera in live (UVC) mode:
# one 1280x720 MJPEG frame holding two ~200-degree fisheye circles side by side.
# The numbers come from the design data (nearly equidistant lenses, r = f * theta, up to
# 100 degrees off-axis; ricohapi/theta-api-specs theta-lens), NOT from a calibration:
# calibrate your unit (e.g. Kalibr's ds/kb models) and replace them. Field reference:
# capture/include/odgs/capture/dual_fisheye.h.
name: theta_s_dual_fisheye
image_width: 1280          # pixels, whole dual-fisheye frame
image_height: 720
blend_band_deg: 10         # feathered seam band width (rays within +-5 deg of the seam mix both lenses)
lenses:
  - name: front            # lens 0 looks along the rig's +z (the ERP image centre)
    model: kannala_brandt  # theta_d = theta (1 + k1 theta^2 + ... + k4 theta^8), theta = atan2(r, z)
    fx: 171.9              # pixels per radian of theta_d (300 px at 100 deg)
    fy: 171.9
    cx: 320.0              # circle centre, full-frame pixels (+0.5 convention)
    cy: 360.0
    k: [0.0, 0.0, 0.0, 0.0]
    fov_deg: 200           # full field of view
    region: [0, 0, 640, 720]           # x, y, w, h of this lens's half of the frame
    R_rig_lens: [1, 0, 0,  0, 1, 0,  0, 0, 1]   # row-major, p_rig = R p_lens
  - name: back             # lens 1: turned 180 deg about the vertical (y) axis
    model: kannala_brandt
    fx: 171.9
    fy: 171.9
    cx: 960.0
    cy: 360.0
    k: [0.0, 0.0, 0.0, 0.0]
    fov_deg: 200
    region: [640, 0, 640, 720]
    R_rig_lens: [-1, 0, 0,  0, 1, 0,  0, 0, -1]
