#include "gonio/vision/axis_calibration.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Dense>
#include <Eigen/SVD>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <sstream>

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

// Reprojection error of one target point in one view of the rotation sequence
// (Dong 2015, eqs. 14-15). Shape of Ceres' simple_bundle_adjuster.
struct AxisReprojectionError {
  AxisReprojectionError(const Eigen::Vector2d& uv, const Eigen::Vector3d& X_t)
      : u(uv.x()), v(uv.y()), X{X_t.x(), X_t.y(), X_t.z()} {}

  template <typename T>
  bool operator()(const T* intr, const T* pout, const T* theta, T* residual) const {
    const T Xt[3] = {T(X[0]), T(X[1]), T(X[2])};
    T uv[2];
    projectAxisPoint(intr, pout, theta[0], Xt, uv);
    residual[0] = uv[0] - T(u);
    residual[1] = uv[1] - T(v);
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Vector2d& uv, const Eigen::Vector3d& X_t) {
    return new ceres::AutoDiffCostFunction<AxisReprojectionError, 2, 9, 10, 1>(
        new AxisReprojectionError(uv, X_t));
  }
  double u, v;
  double X[3];
};

// Planar isometry of the target frame that a relabeling applies: X' = A X + b
// with A extended to a proper 3-D rotation (a mirrored numbering is the board
// turned over).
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

struct Pose {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
};

// Closed form of Theorem 3 (Dong 2015, eqs. 8-13) for one relative transform
// [R_ba, T_ba] (target i <- reference target). Returns R_ac (world -> reference
// target frame columns r1 r2 r3), t and theta; false when degenerate.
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

// Rotation vector of R.
Eigen::Vector3d logRotation(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.axis() * aa.angle();
}

// In words: the views leave a direction of the parameters undetermined (its
// variance is reported as infinite); names the weakest direction's largest
// components. `cols`: the normal matrix's columns in the 19 + theta layout.
std::string poorlyConstrainedWarning(const CovarianceEstimate& ce, const std::vector<int>& cols) {
  static const char* names[19] = {"fx",        "fy",        "cx",        "cy",        "k1",
                                  "k2",        "p1",        "p2",        "k3",        "rvec_wt.x",
                                  "rvec_wt.y", "rvec_wt.z", "rvec_cw.x", "rvec_cw.y", "rvec_cw.z",
                                  "t",         "T_cw.x",    "T_cw.y",    "T_cw.z"};
  std::ostringstream w;
  w << "the calibration is poorly constrained (reciprocal condition of the normal matrix "
    << ce.reciprocal_condition << "): some combination of parameters is not determined by "
    << "these views, its uncertainty is reported as infinite (mostly";
  int shown = 0;
  for (size_t c = 0; c < cols.size() && shown < 3; ++c)
    if (std::abs(ce.weakest_direction[c]) > 0.3) {
      w << " " << (cols[c] < 19 ? names[cols[c]] : "theta");
      ++shown;
    }
  w << ")";
  return w.str();
}

}  // namespace

std::string AxisCalibrationOptions::validate() const {
  if (loss.type != RobustLossType::kNone && !(loss.scale_px > 0))
    return "the robust loss scale must be a positive number of pixels";
  if (max_iterations < 1) return "max_iterations must be at least 1";
  if (refine_intrinsics && !intrinsics) return "refine_intrinsics needs given intrinsics";
  return {};
}

namespace {

// Canonical form of the solved p_out: t > 0 (else turn the world by pi about
// Z_w, which keeps every angle) and Z_w as chooseAxisDirection() says, or
// against it with reverse_direction (else flip it, negating the angles).
// The flips re-parametrise p_out; the covariance goes along with the
// Jacobian of that map, taken numerically with the decisions held fixed.
AxisModel canonicalAxisModel(const double* pout, const AxisCalibrationOptions& options,
                             std::vector<double>* theta, AxisCalibrationResult* res) {
  auto flipT = [](AxisModel a) {
    const Eigen::Matrix3d F = Rz(M_PI);
    a.rvec_world_from_target = rvecFromRotation(F * a.R_world_from_target());
    a.rvec_cam_from_world = rvecFromRotation(a.R_cam_from_world() * F.transpose());
    a.t_mm = -a.t_mm;
    return a;
  };
  const AxisModel raw = AxisModel::fromParams(pout);
  const bool flip_t = raw.t_mm < 0;
  res->direction = chooseAxisDirection(raw.axisDirectionInCamera());
  const bool flip_z = res->direction.flip != options.reverse_direction;
  if (!res->direction.close_call.empty())
    res->warnings.push_back(res->direction.close_call +
                            "; to choose the other sign on purpose, calibrate with the reversed "
                            "direction (gonio calibrate axis --direction reverse) or set the "
                            "axis' direction: -1 in goniod");
  auto canonical = [&](const AxisModel& a) {
    AxisModel b = flip_t ? flipT(a) : a;
    return flip_z ? flippedAxisDirection(b) : b;
  };
  const AxisModel solved = canonical(raw);
  if (flip_z)
    for (double& th : *theta) th = -th;
  for (double& th : *theta) th = wrapAngle(th);
  if (flip_t || flip_z) {
    const auto p0 = raw.params();
    const auto q0 = solved.params();
    Eigen::Matrix<double, 19, 19> Jm = Eigen::Matrix<double, 19, 19>::Identity();
    for (int c = 0; c < 10; ++c) {
      auto p = p0;
      const double h = 1e-7 * std::max(1.0, std::abs(p[c]));
      p[c] += h;
      const auto q = canonical(AxisModel::fromParams(p.data())).params();
      for (int r = 0; r < 10; ++r) Jm(9 + r, 9 + c) = (q[r] - q0[r]) / h;
    }
    res->calibration.covariance = Jm * res->calibration.covariance * Jm.transpose();
  }
  return solved;
}

}  // namespace

AxisCalibrationResult calibrateAxis(const Target& target, const std::vector<LabeledView>& views_in,
                                    int width, int height, const AxisCalibrationOptions& options) {
  AxisCalibrationResult res;
  auto fail = [&](std::string why) {
    res.ok = false;
    res.error = std::move(why);
    return res;
  };
  if (std::string e = target.validate(); !e.empty()) return fail("target: " + e);
  if (std::string e = options.validate(); !e.empty()) return fail(e);
  if (views_in.size() < 3)
    return fail("axis calibration needs at least 3 views (the reference and 2 turned), got " +
                std::to_string(views_in.size()));
  for (const LabeledView& v : views_in) {
    if (v.ids.size() != v.uv.size())
      return fail("view " + v.name + ": ids and points differ in count");
    if (v.ids.size() < 6)
      return fail("view " + v.name + ": " + std::to_string(v.ids.size()) +
                  " points, at least 6 are needed");
    for (size_t k = 0; k < v.ids.size(); ++k) {
      if (v.ids[k] < 0 || v.ids[k] >= target.numPoints())
        return fail("view " + v.name + ": point id " + std::to_string(v.ids[k]) +
                    " is outside the target (0.." + std::to_string(target.numPoints() - 1) + ")");
      if (!v.uv[k].allFinite()) return fail("view " + v.name + ": a point is not finite");
    }
  }
  if (options.intrinsics &&
      (options.intrinsics->width != width || options.intrinsics->height != height))
    return fail("the intrinsics are for " + std::to_string(options.intrinsics->width) + "x" +
                std::to_string(options.intrinsics->height) + " images, these are " +
                std::to_string(width) + "x" + std::to_string(height));

  std::vector<LabeledView> views = views_in;
  const size_t m = views.size();

  // --- Intrinsics and per-view poses.
  CameraIntrinsics cam;
  std::vector<Pose> pose(m);
  bool estimate_intrinsics = !options.intrinsics.has_value();
  if (estimate_intrinsics) {
    IntrinsicCalibrationOptions io;
    io.loss = options.loss;
    io.fix_k3 = options.fix_k3;
    io.fix_tangential = options.fix_tangential;
    const IntrinsicCalibrationResult ir = calibrateIntrinsics(target, views, width, height, io);
    if (!ir.ok)
      return fail("the intrinsics cannot be estimated from this rotation sequence (" + ir.error +
                  "); give calibrated intrinsics");
    for (int k = 0; k < 4; ++k)
      if (!std::isfinite(ir.stddev[k]))
        return fail(
            "the intrinsics cannot be estimated from this rotation sequence (the views do not "
            "determine the focal length and principal point: the target plane has nearly the "
            "same orientation in every view, or the corners are too noisy for it); give "
            "calibrated intrinsics");
    cam = ir.camera;
    for (const std::string& w : ir.warnings)
      res.warnings.push_back("intrinsics from the rotation sequence: " + w);
  } else {
    cam = *options.intrinsics;
  }
  cv::Mat K = (cv::Mat_<double>(3, 3) << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  cv::Mat D(1, 5, CV_64F, cam.dist.data());
  for (size_t i = 0; i < m; ++i) {
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    for (size_t k = 0; k < views[i].ids.size(); ++k) {
      const Eigen::Vector3d X = target.point(views[i].ids[k]);
      obj.emplace_back(X.x(), X.y(), X.z());
      img.emplace_back(views[i].uv[k].x(), views[i].uv[k].y());
    }
    cv::Mat rvec, tvec;
    if (!cv::solvePnP(obj, img, K, D, rvec, tvec, false, cv::SOLVEPNP_IPPE))
      return fail("view " + views[i].name + ": no pose could be computed from its points");
    cv::solvePnPRefineLM(obj, img, K, D, rvec, tvec);
    pose[i].R = rotationFromRvec({rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)});
    pose[i].t = {tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)};
  }

  // --- Consistent corner numbering. A detector may number a view's corners
  // from the other end (or mirrored) when the board has turned far. For each
  // view pick the numbering whose motion from the reference is a rotation
  // about the common axis: the part of its rotation vector off the axis and
  // its translation along the axis (pitch) are zero for the right one.
  {
    const auto syms = target.symmetries();
    const double L = target.square_mm * std::hypot(target.cols, target.rows);
    const Eigen::Isometry3d T0 = [&] {
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = pose[0].R;
      T.translation() = pose[0].t;
      return T;
    }();
    const bool front0 = pose[0].R.col(2).dot(pose[0].t) > 0;
    struct Cand {
      Eigen::Vector3d omega;  // rotation vector of the motion from the reference (camera frame)
      Eigen::Vector3d tr;
      Eigen::Isometry3d pose;
      bool front;
    };
    std::vector<std::vector<Cand>> cands(m);
    for (size_t i = 1; i < m; ++i) {
      Eigen::Isometry3d Ti = Eigen::Isometry3d::Identity();
      Ti.linear() = pose[i].R;
      Ti.translation() = pose[i].t;
      for (const auto& s : syms) {
        // Points labeled k are really target.point(map[k]) = G X_k, so the pose
        // of the true target frame is Ti * G^-1.
        const Eigen::Isometry3d G = relabelingTransform(target, s.map);
        const Eigen::Isometry3d Tg = Ti * G.inverse();
        const Eigen::Isometry3d M = Tg * T0.inverse();
        Cand c;
        c.omega = logRotation(M.linear());
        c.tr = M.translation();
        c.pose = Tg;
        // Which face the camera sees must match the reference view's: a
        // mirrored numbering is the board turned over.
        c.front = (Tg.linear().col(2).dot(Tg.translation()) > 0) == front0;
        cands[i].push_back(c);
      }
    }
    // Cost of a candidate under the hypothesis "the axis is the line through c
    // with direction a": rotation off the axis, and the translation the
    // hypothesis does not explain (t = (I - R) c for a rotation about that
    // line; this also catches a numbering turned about a parallel axis).
    auto cost_of = [&](const Cand& c, const Eigen::Vector3d& a, const Eigen::Vector3d& p) {
      const Eigen::Vector3d off = c.omega - c.omega.dot(a) * a;
      const Eigen::Matrix3d R = rotationFromRvec(c.omega);
      const Eigen::Vector3d dt = (c.tr - (Eigen::Matrix3d::Identity() - R) * p) / L;
      return off.squaredNorm() + dt.squaredNorm() + (c.front ? 0.0 : 100.0);
    };
    double best_total = std::numeric_limits<double>::infinity();
    std::vector<int> best_choice(m, 0);
    for (size_t i = 1; i < m; ++i)
      for (const Cand& ca : cands[i]) {
        if (ca.omega.norm() < 3 * kDeg || !ca.front) continue;
        const Eigen::Vector3d a = ca.omega.normalized();
        // A point on this candidate's axis: least squares of (I - R) p = t_perp, p . a = 0.
        const Eigen::Matrix3d R = rotationFromRvec(ca.omega);
        Eigen::Matrix<double, 4, 3> A;
        A.topRows<3>() = Eigen::Matrix3d::Identity() - R;
        A.row(3) = a.transpose();
        Eigen::Vector4d b;
        b.head<3>() = ca.tr - ca.tr.dot(a) * a;
        b[3] = 0;
        const Eigen::Vector3d p = A.colPivHouseholderQr().solve(b);
        double total = 0;
        std::vector<int> choice(m, 0);
        for (size_t j = 1; j < m; ++j) {
          double bc = std::numeric_limits<double>::infinity();
          for (size_t g = 0; g < cands[j].size(); ++g) {
            const double c = cost_of(cands[j][g], a, p);
            if (c < bc) bc = c, choice[j] = static_cast<int>(g);
          }
          total += bc;
        }
        if (total < best_total) best_total = total, best_choice = choice;
      }
    double max_turn = 0;
    for (size_t i = 1; i < m && std::isfinite(best_total); ++i)
      max_turn = std::max(max_turn, cands[i][best_choice[i]].omega.norm());
    if (!std::isfinite(best_total) || max_turn < 3 * kDeg)
      return fail("the views do not turn: no view is turned by more than 3 deg from the reference");
    for (size_t i = 1; i < m; ++i) {
      const int g = best_choice[i];
      if (g == 0) continue;
      for (int& id : views[i].ids) id = syms[g].map[id];
      pose[i].R = cands[i][g].pose.linear();
      pose[i].t = cands[i][g].pose.translation();
      res.relabeled.push_back(views[i].name + ": corners were numbered " + syms[g].name +
                              " from the reference; renumbered");
    }
  }

  // --- Closed form (Theorem 3) from the best-conditioned relative transform,
  // then every theta_i from its relative rotation about the common axis.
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
    if (best == 0 || !theorem3(R_rel[best], T_rel[best], &R_ac, &t_mm, &th))
      return fail("the closed-form axis solution is degenerate for these views");
  }
  // World frame: R_cw = R_c,t0 * R_t0,w (Dong 2015, eq. 17).
  const Eigen::Matrix3d R_cw = pose[0].R * R_ac;
  const Eigen::Matrix3d R_wt = R_ac.transpose();
  const Eigen::Vector3d T_cw = pose[0].t - R_cw * Eigen::Vector3d(t_mm, 0, 0);
  std::vector<double> theta(m, 0.0);
  {
    for (size_t i = 1; i < m; ++i) {
      // camera-from-target_i = R_cw Rz(theta) R_wt  =>  Rz(theta) = R_cw^T R_ci R_wt^T
      const Eigen::Matrix3d Rz_i = R_cw.transpose() * pose[i].R * R_wt.transpose();
      theta[i] = std::atan2(Rz_i(1, 0) - Rz_i(0, 1), Rz_i(0, 0) + Rz_i(1, 1));
    }
  }
  AxisModel axis;
  axis.rvec_world_from_target = rvecFromRotation(R_wt);
  axis.rvec_cam_from_world = rvecFromRotation(R_cw);
  axis.t_mm = t_mm;
  axis.T_cam_from_world = T_cw;

  // --- Bundle adjustment over p_out, theta_1..m and (optionally) p_in.
  auto intr = cam.params();
  auto pout = axis.params();
  ceres::Problem problem;
  std::vector<ceres::ResidualBlockId> blocks;
  std::vector<std::pair<size_t, size_t>> block_obs;  // (view, k)
  for (size_t i = 0; i < m; ++i)
    for (size_t k = 0; k < views[i].ids.size(); ++k) {
      blocks.push_back(problem.AddResidualBlock(
          AxisReprojectionError::Create(views[i].uv[k], target.point(views[i].ids[k])),
          makeLossFunction(options.loss), intr.data(), pout.data(), &theta[i]));
      block_obs.emplace_back(i, k);
    }
  problem.SetParameterBlockConstant(&theta[0]);
  const bool free_intr = estimate_intrinsics || options.refine_intrinsics;
  std::vector<int> fixed_intr;
  if (!free_intr) {
    problem.SetParameterBlockConstant(intr.data());
  } else {
    if (options.fix_k3) fixed_intr.push_back(8);
    if (options.fix_tangential) fixed_intr.push_back(6), fixed_intr.push_back(7);
    if (!fixed_intr.empty())
      problem.SetManifold(intr.data(), new ceres::SubsetManifold(9, fixed_intr));
  }
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.max_num_iterations = options.max_iterations;
  so.function_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.gradient_tolerance = 1e-14;
  so.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
  res.iterations = static_cast<int>(summary.iterations.size());
  if (!summary.IsSolutionUsable()) return fail("the bundle adjustment failed: " + summary.message);

  // --- Residuals, robust weights.
  res.view_rms_px.assign(m, 0.0);
  std::vector<int> view_n(m, 0);
  double sum2 = 0;
  size_t nobs = 0;
  for (size_t b = 0; b < blocks.size(); ++b) {
    const auto [i, k] = block_obs[b];
    double r[2];
    const double Xt[3] = {target.point(views[i].ids[k]).x(), target.point(views[i].ids[k]).y(), 0};
    double uv[2];
    projectAxisPoint(intr.data(), pout.data(), theta[i], Xt, uv);
    r[0] = uv[0] - views[i].uv[k].x();
    r[1] = uv[1] - views[i].uv[k].y();
    const double e2 = r[0] * r[0] + r[1] * r[1];
    sum2 += e2;
    ++nobs;
    res.view_rms_px[i] += e2;
    ++view_n[i];
    const double w = robustWeight(options.loss, std::sqrt(e2));
    if (w < 0.5)
      res.downweighted.push_back({static_cast<int>(i), views[i].ids[k], std::sqrt(e2), w});
  }
  for (size_t i = 0; i < m; ++i) res.view_rms_px[i] = std::sqrt(res.view_rms_px[i] / view_n[i]);
  res.rms_px = std::sqrt(sum2 / nobs);

  // --- Covariance: theta_i and intrinsics stddevs; rank (Li 2014, ch. 3).
  {
    // Columns: [intr free (9), pout (10), theta_1..m-1]
    ceres::Problem::EvaluateOptions eo;
    std::vector<double*> pblocks;
    pblocks.push_back(intr.data());
    pblocks.push_back(pout.data());
    for (size_t i = 1; i < m; ++i) pblocks.push_back(&theta[i]);
    eo.parameter_blocks = pblocks;
    eo.apply_loss_function = true;
    // Constant / manifold blocks report zero columns in the evaluated Jacobian
    // only for constant ones; we build J ourselves column-wise instead.
    ceres::CRSMatrix crs;
    double cost = 0;
    std::vector<double> resid;
    // Temporarily free the intrinsics so Evaluate returns their columns.
    const bool intr_const = problem.IsParameterBlockConstant(intr.data());
    if (intr_const) problem.SetParameterBlockVariable(intr.data());
    if (problem.GetManifold(intr.data())) problem.SetManifold(intr.data(), nullptr);
    problem.Evaluate(eo, &cost, &resid, nullptr, &crs);
    const int ncols = crs.num_cols;
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, ncols);
    for (int r = 0; r < crs.num_rows; ++r)
      for (int p = crs.rows[r]; p < crs.rows[r + 1]; ++p) J(r, crs.cols[p]) = crs.values[p];
    std::vector<int> cols;
    for (int c = 0; c < 9; ++c) {
      const bool fixed =
          !free_intr || std::find(fixed_intr.begin(), fixed_intr.end(), c) != fixed_intr.end();
      if (!fixed) cols.push_back(c);
    }
    for (int c = 9; c < ncols; ++c) cols.push_back(c);
    Eigen::MatrixXd Js(J.rows(), cols.size());
    for (size_t c = 0; c < cols.size(); ++c) Js.col(c) = J.col(cols[c]);
    const double dof = std::max<double>(1.0, 2.0 * nobs - cols.size());
    const double s2 = 2 * cost / dof;  // residual variance per coordinate
    // s2 (Js^T Js)^-1, infinite along any direction the views do not determine.
    const CovarianceEstimate ce = covarianceFromNormalMatrix(Js.transpose() * Js, s2);
    res.theta_stddev_rad.assign(m, 0.0);
    for (size_t c1 = 0; c1 < cols.size(); ++c1)
      for (size_t c2 = 0; c2 < cols.size(); ++c2)
        if (cols[c1] < 19 && cols[c2] < 19)
          res.calibration.covariance(cols[c1], cols[c2]) = ce.covariance(c1, c2);
    for (size_t c = 0; c < cols.size(); ++c) {
      const double sd = std::sqrt(ce.covariance(c, c));
      const int col = cols[c];
      if (col < 9)
        res.intrinsics_stddev[col] = sd;
      else if (col >= 19)
        res.theta_stddev_rad[col - 19 + 1] = sd;
    }
    if (ce.null_dims > 0) res.warnings.push_back(poorlyConstrainedWarning(ce, cols));
  }

  const AxisModel solved = canonicalAxisModel(pout.data(), options, &theta, &res);

  double tmin = 0, tmax = 0;
  for (double th : theta) tmin = std::min(tmin, th), tmax = std::max(tmax, th);
  res.angle_range_deg = (tmax - tmin) / kDeg;
  if (res.angle_range_deg < 10)
    res.warnings.push_back("the calibration views span only " +
                           std::to_string(res.angle_range_deg).substr(0, 5) +
                           " deg; turn the surface through at least 10 deg (20 deg or more is "
                           "better) or the axis direction is poorly determined");
  res.calibration.camera = CameraIntrinsics::fromParams(intr.data(), width, height);
  res.calibration.target = target;
  res.calibration.axis = solved;
  res.calibration.rms_px = res.rms_px;
  res.theta_rad = theta;
  res.ok = true;
  return res;
}

}  // namespace gonio::vision
