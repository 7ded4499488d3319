#include "gonio/cli/scenes.h"

#include <cmath>

#include "gonio/base/units.h"

namespace gonio::cli {

using namespace io;  // the file formats (gonio/io) are this layer's vocabulary

namespace {

using Eigen::Vector3d;
using gonio::base::kDeg;

Eigen::Matrix3d Rx(double a) { return Eigen::AngleAxisd(a, Vector3d::UnitX()).toRotationMatrix(); }

// Half the board's diagonal (outer inner corners), mm.
double halfDiagonal(const vision::Target& t) {
  return 0.5 * std::hypot((t.cols - 1) * t.square_mm, (t.rows - 1) * t.square_mm);
}

// Camera at C looking at L with `up` (world) pointing up in the image:
// x right, y down, z forward.
void lookAt(const Vector3d& C, const Vector3d& L, const Vector3d& up, vision::AxisModel* m) {
  const Vector3d z = (L - C).normalized();
  const Vector3d x = z.cross(up).normalized();
  const Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.row(0) = x;
  R.row(1) = y;
  R.row(2) = z;
  m->rvec_cam_from_world = vision::rvecFromRotation(R);
  m->T_cam_from_world = -R * C;
}

// "Door" geometries: the camera looks at the board's middle position over the
// range [a, b] from distance D, turned `side_deg` about the axis and raised
// `elev_deg` from the board's normal there; it aims at the mean of the board
// centre's positions at a, (a+b)/2 and b, so the swept arc is centred.
void placeCamera(const vision::Target& t, double a_deg, double b_deg, double D, double elev_deg,
                 double side_deg, vision::AxisModel* m) {
  const Vector3d centre_t((t.cols - 1) * t.square_mm / 2, (t.rows - 1) * t.square_mm / 2, 0);
  const Vector3d c = m->targetPointInWorld(centre_t);
  const double mid = 0.5 * (a_deg + b_deg);
  const Vector3d n = vision::Rz(mid * kDeg) * m->R_world_from_target().col(2);
  Vector3d L = Vector3d::Zero();
  for (double ang : {a_deg, mid, b_deg}) L += vision::Rz(ang * kDeg) * c / 3.0;
  // The printed face is the -z_t side (target z points into the print, as in
  // OpenCV's board poses and vision::renderTarget), so the camera sits on the
  // -n side horizontally, at the height the elevation gives.
  const Vector3d nh = -(vision::Rz(side_deg * kDeg) * n);
  const double e = elev_deg * kDeg;
  const Vector3d dir =
      Vector3d(nh.x() * std::cos(e), nh.y() * std::cos(e), n.z() + std::sin(e)).normalized();
  lookAt(L + D * dir, L, Vector3d::UnitZ(), m);
}

}  // namespace

std::vector<std::string> placementNames() { return {"dong", "oblique", "edge-on", "in-plane"}; }
std::vector<std::string> distortionNames() { return {"none", "mild", "strong"}; }

vision::Target nominalTarget() {
  vision::Target t;
  t.cols = 6;
  t.rows = 8;
  t.square_mm = 30;
  return t;
}

Result<ScenePreset> makeScene(const std::string& placement, const vision::Target& target,
                              const std::string& distortion, int width, int height) {
  if (const std::string why = target.validate(); !why.empty()) return Error{"target: " + why};
  if (width == 0 && height == 0) {
    width = 640;
    height = 480;
  }
  if (width < 64 || height < 64 || width > 10000 || height > 10000)
    return Error{"image size " + std::to_string(width) + "x" + std::to_string(height) +
                 " is out of range (64..10000 per side)"};
  ScenePreset s;
  s.name = placement;
  s.target = target;
  // Dong 2015 sec. 5.A camera, scaled with the image width.
  const double k = width / 640.0;
  s.camera.width = width;
  s.camera.height = height;
  s.camera.fx = s.camera.fy = 800 * k;
  s.camera.cx = width / 2.0 + 2 * k;
  s.camera.cy = height / 2.0 + 3 * k;
  if (distortion == "none") {
  } else if (distortion == "mild") {
    s.camera.dist = {-0.08, 0.02, 0, 0, 0};
  } else if (distortion == "strong") {
    s.camera.dist = {-0.28, 0.10, 0.0008, -0.0005, 0};
  } else {
    return Error{"unknown distortion '" + distortion + "' (none, mild, strong)"};
  }
  // Lengths scale with the board so it fills the same part of the image.
  const double scale = halfDiagonal(target) / halfDiagonal(nominalTarget());
  vision::AxisModel& m = s.axis;
  if (placement == "dong") {
    m.rvec_world_from_target = vision::rvecFromRotation(Rx(-60 * kDeg));
    m.t_mm = 200 * scale;
    placeCamera(target, 0, 90, 850 * scale, -25, 0, &m);
    s.calib_min_deg = 0, s.calib_max_deg = 90, s.test_min_deg = 0, s.test_max_deg = 90;
  } else if (placement == "oblique") {
    m.rvec_world_from_target = vision::rvecFromRotation(Rx(-90 * kDeg));
    m.t_mm = 60 * scale;
    placeCamera(target, -30, 30, 650 * scale, 15, 30, &m);
    s.calib_min_deg = -30, s.calib_max_deg = 30, s.test_min_deg = -30, s.test_max_deg = 30;
  } else if (placement == "edge-on") {
    m.rvec_world_from_target = vision::rvecFromRotation(Rx(-90 * kDeg));
    m.t_mm = 40 * scale;
    placeCamera(target, -80, 80, 650 * scale, 0, 0, &m);
    s.calib_min_deg = -50, s.calib_max_deg = 50, s.test_min_deg = -80, s.test_max_deg = 80;
  } else if (placement == "in-plane") {
    // Board in the world XY plane, turned so its centre lies on +X at 31 % of
    // the half-diagonal from the axis.
    const double w = (target.cols - 1) * target.square_mm, h = (target.rows - 1) * target.square_mm;
    const double hd = halfDiagonal(target);
    // Turned over (Rx(pi)) so the printed face looks up at the camera.
    m.rvec_world_from_target = vision::rvecFromRotation(vision::Rz(std::atan2(h, w)) * Rx(M_PI));
    m.t_mm = -hd + 0.31 * hd;
    lookAt(Vector3d(10, 5, 750) * scale, Vector3d::Zero(), Vector3d::UnitY(), &m);
    s.calib_min_deg = -180, s.calib_max_deg = 180, s.test_min_deg = -180, s.test_max_deg = 180;
  } else {
    std::string names;
    for (const auto& n : placementNames()) names += (names.empty() ? "" : ", ") + n;
    return Error{"unknown placement '" + placement + "' (" + names + ")"};
  }
  if (vision::canonicalizeAxisDirection(&m)) {
    // Angles change sign with the axis direction; keep the same physical range.
    s.calib_min_deg = -s.calib_min_deg;
    s.calib_max_deg = -s.calib_max_deg;
    std::swap(s.calib_min_deg, s.calib_max_deg);
    s.test_min_deg = -s.test_min_deg;
    s.test_max_deg = -s.test_max_deg;
    std::swap(s.test_min_deg, s.test_max_deg);
  }
  return s;
}

}  // namespace gonio::cli
