%YAML:1.0
---
# gonio single-axis calibration (Dong 2015): camera, target, axis
kind: axis
calibration_time: "2026-12-15T07:51:52Z"
gonio_version: "0.1.0"
source: gonio simulate --placement oblique (the true model)
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 800., 0., 322., 0., 800., 243., 0., 0., 1. ]
# k1, k2, p1, p2, k3
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -8.0000000000000002e-02, 2.0000000000000000e-02, 0., 0., 0. ]
rms_px: 0.
loss: none
loss_scale_px: 1.
intrinsics_source: truth
nframes: 10
frames:
   - c000
   - c001
   - c002
   - c003
   - c004
   - c005
   - c006
   - c007
   - c008
   - c009
per_view_rms_px: []
# 1-sigma of each intrinsic parameter; 0 = held fixed
intrinsics_stddev:
   fx: 0.
   fy: 0.
   cx: 0.
   cy: 0.
   k1: 0.
   k2: 0.
   p1: 0.
   p2: 0.
   k3: 0.
warnings:
   []
target:
   type: checkerboard
   cols: 6
   rows: 8
   square_mm: 30.
# p_out (Dong 2015 eqs. 14-15): X_w = Rz(theta) (R_wt X_t + (t, 0, 0)), X_cam = R_cw X_w + T_cw; Z_w = axis, oriented by axis_direction_rule
axis:
   rvec_world_from_target: [ -1.5707963267948963e+00, 0., 0. ]
   rvec_cam_from_world: [ 1.7853034837671280e+00, 4.7837062671987185e-01,
       -3.6706669213856674e-01 ]
   t_mm: 60.
   T_cam_from_world: [ -1.0647114317029980e+02, -1.1733211433704949e+02,
       6.8220056502394073e+02 ]
   direction_in_camera: [ 2.7755575615628914e-17,
       -9.6592582628906831e-01, -2.5881904510252085e-01 ]
   point_in_camera: [ -1.0647114317029980e+02, -1.1733211433704949e+02,
       6.8220056502394073e+02 ]
frame_angles_deg: [ 0., -2.9107489039916448e+01, -2.2423953090892017e+01,
    -1.3658567307703080e+01, -9.8598384772218211e+00,
    -9.9401257478053395e-01, 9.4090536527411786e+00,
    1.3138347549934878e+01, 1.7162833600474443e+01,
    2.7132314324680642e+01 ]
frame_angle_stddev_deg: []
# the sign rule that oriented the axis (README, "The sign of the angle"): towards_camera, up_in_image or right_in_image; reversed 1 = against the rule on purpose
axis_direction_rule: up_in_image
axis_direction_reversed: 0
# covariance of [fx fy cx cy k1 k2 p1 p2 k3, p_out (10)]: px, mm, rad; propagated into every angle's sigma (all zero: an exact model, e.g. a simulation's truth)
covariance: !!opencv-matrix
   rows: 19
   cols: 19
   dt: d
   data: [ 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0., 0.,
       0., 0., 0., 0., 0., 0., 0., 0., 0., 0. ]
# required last node: a file without it is incomplete and refused
end_of_calibration: complete
