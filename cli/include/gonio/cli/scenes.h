// Camera / axis / target geometries ("placements") for `gonio simulate`, the
// benchmarks and the tests. Each is designed for the nominal board (6 x 8
// inner corners, 30 mm) and scaled to the board actually used, so that the
// board fills about the same part of the image; intrinsics scale with the
// image width. Angles are in the canonical convention of axis_model.h (the
// model is canonicalised here and the ranges follow it: dong, oblique and
// edge-on have the axis (world +Z) up in the image, rule up_in_image; in-plane
// has it towards the camera, rule towards_camera).
//
//   dong      Dong 2015 sec. 5.A: 640x480, fx = fy = 800, (cx, cy) = (322, 243),
//             t = 200 mm, rotation range (0, 90) deg, board seen at 24-49 deg.
//             The paper's literal rvec_wt, rvec_cw, T_cw put the board behind
//             the camera under eqs. (14-15) as written (and the paper does not
//             give its rotation-vector convention), so this keeps the paper's
//             camera, board, t and range and places the camera (on the printed
//             side) so the board stays in view over the whole range.
//   oblique   a rudder: board plane containing the hinge axis, camera 30 deg to
//             the side and 15 deg above the board's normal, -30..30 deg.
//   edge-on   board plane containing the axis, camera facing it at 0 deg,
//             -80..80 deg: near the ends the board is almost edge-on and the
//             eligibility check must refuse (calibration frames stay in -50..50).
//   in-plane  board perpendicular to the axis (lying in the plane of rotation),
//             camera looking along the axis, the whole turn (-180, 180]; the
//             board's centre is off the axis so no grid symmetry aliases the angle.
#pragma once

#include <string>
#include <vector>

#include "gonio/io/result.h"
#include "gonio/vision/axis_model.h"

namespace gonio::cli {

struct ScenePreset {
  std::string name;
  vision::CameraIntrinsics camera;
  vision::Target target;
  vision::AxisModel axis;                       // canonical (canonicalizeAxisDirection)
  double calib_min_deg = 0, calib_max_deg = 0;  // unoccluded, eligible range for calibration
  double test_min_deg = 0, test_max_deg = 0;    // range of test angles
};

std::vector<std::string> placementNames();   // dong, oblique, edge-on, in-plane
std::vector<std::string> distortionNames();  // none, mild, strong
vision::Target nominalTarget();              // 6 x 8, 30 mm

// `width` x `height` image (0, 0 = the preset's 640 x 480).
io::Result<ScenePreset> makeScene(const std::string& placement, const vision::Target& target,
                                  const std::string& distortion = "none", int width = 0,
                                  int height = 0);

}  // namespace gonio::cli
