#include "gonio/vision/axis_calibration.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>

#include "axis_calibration_stages.h"
#include "gonio/base/units.h"
#include "gonio/vision/covariance.h"

namespace gonio::vision {
namespace {

using gonio::base::kDeg;

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

// Rotation vector of R.
Eigen::Vector3d logRotation(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

Eigen::Isometry3d isometry(const axis_stages::Pose& p) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = p.R;
  T.translation() = p.t;
  return T;
}

// One numbering of one view: its motion from the reference view.
struct NumberingCandidate {
  Eigen::Vector3d omega;  // rotation vector of the motion from the reference (camera frame)
  Eigen::Vector3d tr;
  Eigen::Isometry3d pose;
  bool front;
};

// cands[i][g]: view i (i >= 1) under symmetry g of the target.
std::vector<std::vector<NumberingCandidate>> numberingCandidates(
    const Target& target, const std::vector<axis_stages::Pose>& pose) {
  const auto syms = target.symmetries();
  const size_t m = pose.size();
  const Eigen::Isometry3d T0 = isometry(pose[0]);
  const bool front0 = pose[0].R.col(2).dot(pose[0].t) > 0;
  std::vector<std::vector<NumberingCandidate>> cands(m);
  for (size_t i = 1; i < m; ++i) {
    const Eigen::Isometry3d Ti = isometry(pose[i]);
    for (const auto& s : syms) {
      // Points labeled k are really target.point(map[k]) = G X_k, so the pose
      // of the true target frame is Ti * G^-1.
      const Eigen::Isometry3d G = axis_stages::relabelingTransform(target, s.map);
      const Eigen::Isometry3d Tg = Ti * G.inverse();
      const Eigen::Isometry3d M = Tg * T0.inverse();
      NumberingCandidate c;
      c.omega = logRotation(M.linear());
      c.tr = M.translation();
      c.pose = Tg;
      // Which face the camera sees must match the reference view's: a
      // mirrored numbering is the board turned over.
      c.front = (Tg.linear().col(2).dot(Tg.translation()) > 0) == front0;
      cands[i].push_back(c);
    }
  }
  return cands;
}

// Cost of a candidate under the hypothesis "the axis is the line through p
// with direction a": rotation off the axis, and the translation the
// hypothesis does not explain (t = (I - R) p for a rotation about that
// line; this also catches a numbering turned about a parallel axis).
double numberingCost(const NumberingCandidate& c, const Eigen::Vector3d& a,
                     const Eigen::Vector3d& p, double L) {
  const Eigen::Vector3d off = c.omega - c.omega.dot(a) * a;
  const Eigen::Matrix3d R = rotationFromRvec(c.omega);
  const Eigen::Vector3d dt = (c.tr - (Eigen::Matrix3d::Identity() - R) * p) / L;
  return off.squaredNorm() + dt.squaredNorm() + (c.front ? 0.0 : 100.0);
}

// A point on a candidate's axis (direction a): least squares of
// (I - R) p = t_perp, p . a = 0.
Eigen::Vector3d axisPointOf(const NumberingCandidate& ca, const Eigen::Vector3d& a) {
  const Eigen::Matrix3d R = rotationFromRvec(ca.omega);
  Eigen::Matrix<double, 4, 3> A;
  A.topRows<3>() = Eigen::Matrix3d::Identity() - R;
  A.row(3) = a.transpose();
  Eigen::Vector4d b;
  b.head<3>() = ca.tr - ca.tr.dot(a) * a;
  b[3] = 0;
  return A.colPivHouseholderQr().solve(b);
}

// True when some physically plausible numbering of the view (the board seen
// from the same face as in the reference) turns it by less than 3 deg.
bool hasSmallTurnNumbering(const std::vector<NumberingCandidate>& view) {
  for (const NumberingCandidate& c : view)
    if (c.front && c.omega.norm() < 3 * kDeg) return true;
  return false;
}

struct AxisFit {
  double total = 0;         // sum over the turned views of their least cost
  std::vector<int> choice;  // per view: the numbering of least cost
};

// Every turned view's best numbering under the axis that `ca` proposes (its
// rotation about its own axis).
AxisFit fitProposedAxis(const std::vector<std::vector<NumberingCandidate>>& cands,
                        const NumberingCandidate& ca, double L) {
  const Eigen::Vector3d a = ca.omega.normalized();
  const Eigen::Vector3d p = axisPointOf(ca, a);
  AxisFit fit;
  fit.choice.assign(cands.size(), 0);
  for (size_t j = 1; j < cands.size(); ++j) {
    double bc = std::numeric_limits<double>::infinity();
    for (size_t g = 0; g < cands[j].size(); ++g) {
      const double c = numberingCost(cands[j][g], a, p, L);
      if (c < bc) bc = c, fit.choice[j] = static_cast<int>(g);
    }
    fit.total += bc;
  }
  return fit;
}

}  // namespace

std::string AxisCalibrationOptions::validate() const {
  if (loss.type != RobustLossType::kNone && !(loss.scale_px > 0))
    return "the robust loss scale must be a positive number of pixels";
  if (max_iterations < 1) return "max_iterations must be at least 1";
  if (refine_intrinsics && !intrinsics) return "refine_intrinsics needs given intrinsics";
  return {};
}

namespace axis_stages {

std::string checkAxisInput(const Target& target, const std::vector<LabeledView>& views, int width,
                           int height, const AxisCalibrationOptions& options) {
  if (std::string e = target.validate(); !e.empty()) return "target: " + e;
  if (std::string e = options.validate(); !e.empty()) return e;
  if (views.size() < 3)
    return "axis calibration needs at least 3 views (the reference and 2 turned), got " +
           std::to_string(views.size());
  for (const LabeledView& v : views) {
    if (v.ids.size() != v.uv.size()) return "view " + v.name + ": ids and points differ in count";
    if (v.ids.size() < 6)
      return "view " + v.name + ": " + std::to_string(v.ids.size()) +
             " points, at least 6 are needed";
    for (size_t k = 0; k < v.ids.size(); ++k) {
      if (v.ids[k] < 0 || v.ids[k] >= target.numPoints())
        return "view " + v.name + ": point id " + std::to_string(v.ids[k]) +
               " is outside the target (0.." + std::to_string(target.numPoints() - 1) + ")";
      if (!v.uv[k].allFinite()) return "view " + v.name + ": a point is not finite";
    }
  }
  if (options.intrinsics &&
      (options.intrinsics->width != width || options.intrinsics->height != height))
    return "the intrinsics are for " + std::to_string(options.intrinsics->width) + "x" +
           std::to_string(options.intrinsics->height) + " images, these are " +
           std::to_string(width) + "x" + std::to_string(height);
  return {};
}

namespace {

// Intrinsics estimated from the rotation sequence itself, as Dong 2015 does.
CameraAndPoses intrinsicsFromSequence(const Target& target, const std::vector<LabeledView>& views,
                                      int width, int height,
                                      const AxisCalibrationOptions& options) {
  CameraAndPoses out;
  out.estimated = true;
  IntrinsicCalibrationOptions io;
  io.loss = options.loss;
  io.fix_k3 = options.fix_k3;
  io.fix_tangential = options.fix_tangential;
  const IntrinsicCalibrationResult ir = calibrateIntrinsics(target, views, width, height, io);
  if (!ir.ok) {
    out.error = "the intrinsics cannot be estimated from this rotation sequence (" + ir.error +
                "); give calibrated intrinsics";
    return out;
  }
  for (int k = 0; k < 4; ++k)
    if (!std::isfinite(ir.stddev[k])) {
      out.error =
          "the intrinsics cannot be estimated from this rotation sequence (the views do not "
          "determine the focal length and principal point: the target plane has nearly the "
          "same orientation in every view, or the corners are too noisy for it); give "
          "calibrated intrinsics";
      return out;
    }
  out.camera = ir.camera;
  out.warnings = ir.warnings;
  return out;
}

}  // namespace

CameraAndPoses intrinsicsAndPoses(const Target& target, const std::vector<LabeledView>& views,
                                  int width, int height, const AxisCalibrationOptions& options) {
  CameraAndPoses out;
  if (!options.intrinsics) {
    out = intrinsicsFromSequence(target, views, width, height, options);
    if (!out.error.empty()) return out;
  } else {
    out.camera = *options.intrinsics;
  }
  CameraIntrinsics& cam = out.camera;
  cv::Mat K = (cv::Mat_<double>(3, 3) << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  cv::Mat D(1, 5, CV_64F, cam.dist.data());
  out.poses.resize(views.size());
  for (size_t i = 0; i < views.size(); ++i) {
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    for (size_t k = 0; k < views[i].ids.size(); ++k) {
      const Eigen::Vector3d X = target.point(views[i].ids[k]);
      obj.emplace_back(X.x(), X.y(), X.z());
      img.emplace_back(views[i].uv[k].x(), views[i].uv[k].y());
    }
    cv::Mat rvec, tvec;
    if (!cv::solvePnP(obj, img, K, D, rvec, tvec, false, cv::SOLVEPNP_IPPE)) {
      out.error = "view " + views[i].name + ": no pose could be computed from its points";
      return out;
    }
    cv::solvePnPRefineLM(obj, img, K, D, rvec, tvec);
    out.poses[i].R = rotationFromRvec({rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)});
    out.poses[i].t = {tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)};
  }
  return out;
}

Eigen::Isometry3d relabelingTransform(const Target& target, const std::vector<int>& map) {
  // Fit from three non-collinear points: 0, cols-1, (rows-1)*cols.
  const int i0 = 0, i1 = target.cols - 1, i2 = (target.rows - 1) * target.cols;
  const Eigen::Vector3d p0 = target.point(i0), p1 = target.point(i1), p2 = target.point(i2);
  const Eigen::Vector3d q0 = target.point(map[i0]), q1 = target.point(map[i1]),
                        q2 = target.point(map[i2]);
  Eigen::Matrix2d P, Q;
  P.col(0) = (p1 - p0).head<2>();
  P.col(1) = (p2 - p0).head<2>();
  Q.col(0) = (q1 - q0).head<2>();
  Q.col(1) = (q2 - q0).head<2>();
  const Eigen::Matrix2d A2 = Q * P.inverse();
  Eigen::Matrix3d A = Eigen::Matrix3d::Identity();
  A.topLeftCorner<2, 2>() = A2;
  A(2, 2) = A2.determinant() > 0 ? 1 : -1;
  Eigen::Isometry3d G = Eigen::Isometry3d::Identity();
  G.linear() = A;
  G.translation() = q0 - A * p0;
  return G;
}

// A detector may number a view's corners from the other end (or mirrored)
// when the board has turned far. Each turned view's numberings in turn
// propose the axis (the rotation about its own axis); every view then takes
// the numbering that fits that axis best, and the proposal with the least
// total cost wins: for the right numbering the part of the rotation vector
// off the axis and the translation along it (pitch) are zero.
//
// Only a view that turns by 3 deg or more in every plausible numbering
// proposes. A view with a numbering that turns less tells no axis: a small
// turn's axis is lost in the noise, and its other numberings are the board's
// symmetry, not a motion (turned 2 deg and numbered from the other end, it is
// a ~178 deg turn about the board's normal). Were it to propose, that artefact
// would win whenever the other views barely turn too: the proposer fits its
// own axis at no cost, and a view that barely turns fits any axis. Such a
// view is still renumbered under another view's axis (a 180 deg turn in the
// board's plane, detected as a shift). No proposer: every view has a
// numbering that turns less than 3 deg, the views do not turn.
Renumbering consistentNumbering(const Target& target, const std::vector<Pose>& pose) {
  const size_t m = pose.size();
  const double L = target.square_mm * std::hypot(target.cols, target.rows);
  const auto cands = numberingCandidates(target, pose);
  double best_total = std::numeric_limits<double>::infinity();
  std::vector<int> best_choice(m, 0);
  for (size_t i = 1; i < m; ++i) {
    if (hasSmallTurnNumbering(cands[i])) continue;
    for (const NumberingCandidate& ca : cands[i]) {
      if (!ca.front) continue;
      AxisFit fit = fitProposedAxis(cands, ca, L);
      if (fit.total < best_total) best_total = fit.total, best_choice = std::move(fit.choice);
    }
  }
  Renumbering out;
  for (size_t i = 1; i < m && std::isfinite(best_total); ++i)
    out.max_turn_rad = std::max(out.max_turn_rad, cands[i][best_choice[i]].omega.norm());
  if (!std::isfinite(best_total) || out.max_turn_rad < 3 * kDeg) {
    out.error = "the views do not turn: no view is turned by more than 3 deg from the reference";
    return out;
  }
  out.symmetry = best_choice;
  out.poses = pose;
  for (size_t i = 1; i < m; ++i) {
    const int g = best_choice[i];
    if (g == 0) continue;
    out.poses[i].R = cands[i][g].pose.linear();
    out.poses[i].t = cands[i][g].pose.translation();
  }
  return out;
}

std::vector<std::string> renumberViews(const Target& target, const Renumbering& r,
                                       std::vector<LabeledView>* views) {
  const auto syms = target.symmetries();
  std::vector<std::string> relabeled;
  for (size_t i = 1; i < r.symmetry.size(); ++i) {
    const int g = r.symmetry[i];
    if (g == 0) continue;
    for (int& id : (*views)[i].ids) id = syms[g].map[id];
    relabeled.push_back((*views)[i].name + ": corners were numbered " + syms[g].name +
                        " from the reference; renumbered");
  }
  return relabeled;
}

bool theorem3(const Eigen::Matrix3d& R_ba, const Eigen::Vector3d& T_ba, Eigen::Matrix3d* R_ac,
              double* t, double* theta) {
  const Eigen::Matrix3d E = skew(T_ba) * R_ba;
  const Eigen::Matrix3d S = E.transpose() - E;
  const Eigen::Vector3d vs(S(2, 1), S(0, 2), S(1, 0));  // eq. 9
  const double n = vs.norm();
  if (n < 1e-12) return false;
  const Eigen::Vector3d r2 = vs / n;
  const double mu = n / 2;  // eq. 10: t sin(theta)
  const Eigen::Matrix3d M = E / mu + skew(r2);
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullV);
  Eigen::Vector3d r1 = svd.matrixV().col(2);  // eq. 11
  r1 = (r1 - r1.dot(r2) * r2).normalized();
  Eigen::Vector3d r3 = r1.cross(r2);
  // eq. 12: theta = 2 atan(A^T B / A^T A), A = vec(r2 r3^T + r3 r2^T), B = vec(M)
  const Eigen::Matrix3d Am = r2 * r3.transpose() + r3 * r2.transpose();
  const double AtB = (Am.array() * M.array()).sum();
  const double AtA = (Am.array() * Am.array()).sum();
  double th = 2 * std::atan(AtB / AtA);
  double tt = mu / std::sin(th);  // eq. 13
  // r1 has a sign ambiguity (a singular vector); t > 0 by convention (sec. 4.A).
  if (tt < 0) {
    r1 = -r1;
    r3 = r1.cross(r2);
    const Eigen::Matrix3d Am2 = r2 * r3.transpose() + r3 * r2.transpose();
    th = 2 * std::atan((Am2.array() * M.array()).sum() / (Am2.array() * Am2.array()).sum());
    tt = mu / std::sin(th);
  }
  if (!std::isfinite(tt) || !std::isfinite(th)) return false;
  R_ac->col(0) = r1;
  R_ac->col(1) = r2;
  R_ac->col(2) = r3;
  *t = tt;
  *theta = th;
  return true;
}

ClosedForm closedFormAxis(const std::vector<Pose>& pose) {
  const size_t m = pose.size();
  ClosedForm out;
  Eigen::Matrix3d R_ac;  // world -> reference target frame (columns r1 r2 r3 in target coords)
  double t_mm = 0;
  {
    size_t best = 0;
    double best_s = -1;
    std::vector<Eigen::Matrix3d> R_rel(m);
    std::vector<Eigen::Vector3d> T_rel(m);
    for (size_t i = 1; i < m; ++i) {
      R_rel[i] = pose[i].R.transpose() * pose[0].R;  // eq. 16
      T_rel[i] = pose[i].R.transpose() * (pose[0].t - pose[i].t);
      const double s = std::abs(Eigen::AngleAxisd(R_rel[i]).angle());
      const double sn = std::abs(std::sin(s));
      if (sn > best_s) best_s = sn, best = i;
    }
    double th = 0;
    if (best == 0 || !theorem3(R_rel[best], T_rel[best], &R_ac, &t_mm, &th)) return out;
  }
  // World frame: R_cw = R_c,t0 * R_t0,w (Dong 2015, eq. 17).
  const Eigen::Matrix3d R_cw = pose[0].R * R_ac;
  const Eigen::Matrix3d R_wt = R_ac.transpose();
  const Eigen::Vector3d T_cw = pose[0].t - R_cw * Eigen::Vector3d(t_mm, 0, 0);
  out.theta.assign(m, 0.0);
  for (size_t i = 1; i < m; ++i) {
    // camera-from-target_i = R_cw Rz(theta) R_wt  =>  Rz(theta) = R_cw^T R_ci R_wt^T
    const Eigen::Matrix3d Rz_i = R_cw.transpose() * pose[i].R * R_wt.transpose();
    out.theta[i] = std::atan2(Rz_i(1, 0) - Rz_i(0, 1), Rz_i(0, 0) + Rz_i(1, 1));
  }
  out.axis.rvec_world_from_target = rvecFromRotation(R_wt);
  out.axis.rvec_cam_from_world = rvecFromRotation(R_cw);
  out.axis.t_mm = t_mm;
  out.axis.T_cam_from_world = T_cw;
  out.ok = true;
  return out;
}

// The flips re-parametrise p_out; the covariance goes along with the
// Jacobian of that map, taken numerically with the decisions held fixed.
CanonicalForm canonicalForm(const std::array<double, AxisModel::kNumParams>& pout,
                            bool reverse_direction, std::vector<double> theta,
                            const Eigen::Matrix<double, AxisCalibration::kNumParams,
                                                AxisCalibration::kNumParams>& covariance) {
  auto flipT = [](AxisModel a) {
    const Eigen::Matrix3d F = Rz(M_PI);
    a.rvec_world_from_target = rvecFromRotation(F * a.R_world_from_target());
    a.rvec_cam_from_world = rvecFromRotation(a.R_cam_from_world() * F.transpose());
    a.t_mm = -a.t_mm;
    return a;
  };
  CanonicalForm out;
  const AxisModel raw = AxisModel::fromParams(pout.data());
  const bool flip_t = raw.t_mm < 0;
  out.direction = chooseAxisDirection(raw.axisDirectionInCamera());
  const bool flip_z = out.direction.flip != reverse_direction;
  if (!out.direction.close_call.empty())
    out.warning = out.direction.close_call +
                  "; to choose the other sign on purpose, calibrate with the reversed "
                  "direction (gonio calibrate axis --direction reverse) or set the "
                  "axis' direction: -1 in goniod";
  auto canonical = [&](const AxisModel& a) {
    AxisModel b = flip_t ? flipT(a) : a;
    return flip_z ? flippedAxisDirection(b) : b;
  };
  out.axis = canonical(raw);
  if (flip_z)
    for (double& th : theta) th = -th;
  for (double& th : theta) th = wrapAngle(th);
  out.theta = std::move(theta);
  out.covariance = covariance;
  if (flip_t || flip_z) {
    const auto p0 = raw.params();
    const auto q0 = out.axis.params();
    Eigen::Matrix<double, 19, 19> Jm = Eigen::Matrix<double, 19, 19>::Identity();
    for (int c = 0; c < 10; ++c) {
      auto p = p0;
      const double h = 1e-7 * std::max(1.0, std::abs(p[c]));
      p[c] += h;
      const auto q = canonical(AxisModel::fromParams(p.data())).params();
      for (int r = 0; r < 10; ++r) Jm(9 + r, 9 + c) = (q[r] - q0[r]) / h;
    }
    out.covariance = Jm * covariance * Jm.transpose();
  }
  return out;
}

}  // namespace axis_stages

// The stages in order; each failure keeps what the earlier stages reported.
AxisCalibrationResult calibrateAxis(const Target& target, const std::vector<LabeledView>& views_in,
                                    int width, int height, const AxisCalibrationOptions& options) {
  using namespace axis_stages;
  AxisCalibrationResult res;
  auto fail = [&](std::string why) {
    res.ok = false;
    res.error = std::move(why);
    return res;
  };
  if (std::string e = checkAxisInput(target, views_in, width, height, options); !e.empty())
    return fail(e);
  std::vector<LabeledView> views = views_in;

  const CameraAndPoses start = intrinsicsAndPoses(target, views, width, height, options);
  for (const std::string& w : start.warnings)
    res.warnings.push_back("intrinsics from the rotation sequence: " + w);
  if (!start.error.empty()) return fail(start.error);

  const Renumbering numbering = consistentNumbering(target, start.poses);
  if (!numbering.error.empty()) return fail(numbering.error);
  res.relabeled = renumberViews(target, numbering, &views);

  const ClosedForm closed = closedFormAxis(numbering.poses);
  if (!closed.ok) return fail("the closed-form axis solution is degenerate for these views");

  AxisParameters params;
  params.intr = start.camera.params();
  params.pout = closed.axis.params();
  params.theta = closed.theta;
  BundleAdjustment ba;
  adjustBundle(target, views, options, intrinsicsFreedom(start.estimated, options), &params, &ba);
  res.iterations = ba.iterations;
  if (!ba.error.empty()) return fail(ba.error);

  AxisResiduals residuals = axisResiduals(target, views, options.loss, params);
  res.view_rms_px = std::move(residuals.view_rms_px);
  res.rms_px = residuals.rms_px;
  res.downweighted = std::move(residuals.downweighted);

  const AxisCovariance cov = axisCovariance(residuals.observations, &params, &ba);
  res.theta_stddev_rad = cov.theta_stddev_rad;
  res.intrinsics_stddev = cov.intrinsics_stddev;
  if (!cov.warning.empty()) res.warnings.push_back(cov.warning);

  CanonicalForm canon =
      canonicalForm(params.pout, options.reverse_direction, params.theta, cov.covariance);
  res.direction = canon.direction;
  if (!canon.warning.empty()) res.warnings.push_back(canon.warning);

  double tmin = 0, tmax = 0;
  for (double th : canon.theta) tmin = std::min(tmin, th), tmax = std::max(tmax, th);
  res.angle_range_deg = (tmax - tmin) / kDeg;
  if (res.angle_range_deg < 10)
    res.warnings.push_back("the calibration views span only " +
                           std::to_string(res.angle_range_deg).substr(0, 5) +
                           " deg; turn the surface through at least 10 deg (20 deg or more is "
                           "better) or the axis direction is poorly determined");
  res.calibration.camera = CameraIntrinsics::fromParams(params.intr.data(), width, height);
  res.calibration.target = target;
  res.calibration.axis = canon.axis;
  res.calibration.covariance = canon.covariance;
  res.calibration.rms_px = res.rms_px;
  res.theta_rad = std::move(canon.theta);
  res.ok = true;
  return res;
}

}  // namespace gonio::vision
