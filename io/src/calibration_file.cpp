#include "gonio/io/calibration_file.h"

#include <cmath>
#include <cstdio>
#include <ctime>
#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>

#include "gonio/io/atomic_file.h"
#include "gonio/io/target_file.h"

#ifndef GONIO_VERSION
#define GONIO_VERSION "unknown"
#endif

namespace gonio::io {

namespace {

// The last node of every file gonio writes: a file without it was cut short.
constexpr const char* kEndNode = "end_of_calibration";
constexpr const char* kEndValue = "complete";

constexpr const char* kStddevNames[vision::CameraIntrinsics::kNumParams] = {
    "fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};

void writeVec3(cv::FileStorage& fs, const char* key, const Eigen::Vector3d& v) {
  fs << key << "[:" << v[0] << v[1] << v[2] << "]";
}

void writeDoubles(cv::FileStorage& fs, const char* key, const std::vector<double>& v) {
  fs << key << "[:";
  for (double x : v) fs << x;
  fs << "]";
}

void writeStrings(cv::FileStorage& fs, const char* key, const std::vector<std::string>& v) {
  fs << key << "[";
  for (const auto& s : v) fs << s;
  fs << "]";
}

std::string orUnknown(const std::string& s) { return s.empty() ? "unknown" : s; }

// --- reading --------------------------------------------------------------

struct Reader {
  const std::string& path;

  Error missing(const std::string& node) const {
    return Error{path + ": missing node '" + node + "'"};
  }
  Error bad(const std::string& node, const std::string& what) const {
    return Error{path + ": node '" + node + "': " + what};
  }

  Result<double> number(const cv::FileNode& n, const std::string& node) const {
    if (n.empty() || n.isNone()) return missing(node);
    if (!n.isReal() && !n.isInt()) return bad(node, "expected a number");
    const double v = static_cast<double>(n);
    if (!std::isfinite(v)) return bad(node, "not a finite number");
    return v;
  }
  // A standard deviation or variance: >= 0, or +inf where the calibration's
  // views do not determine it (written as .Inf).
  Result<double> spread(const cv::FileNode& n, const std::string& node) const {
    if (n.empty() || n.isNone()) return missing(node);
    if (!n.isReal() && !n.isInt()) return bad(node, "expected a number");
    const double v = static_cast<double>(n);
    if (std::isnan(v) || v < 0) return bad(node, "expected a number >= 0 or .Inf");
    return v;
  }
  Result<int> integer(const cv::FileNode& n, const std::string& node) const {
    if (n.empty() || n.isNone()) return missing(node);
    if (!n.isInt()) return bad(node, "expected an integer");
    return static_cast<int>(n);
  }
  Result<std::string> string(const cv::FileNode& n, const std::string& node) const {
    if (n.empty() || n.isNone()) return missing(node);
    if (!n.isString()) return bad(node, "expected a string");
    return static_cast<std::string>(n);
  }
  Result<std::vector<double>> doubles(const cv::FileNode& n, const std::string& node,
                                      int expected_size = -1) const {
    if (n.empty() || n.isNone()) return missing(node);
    if (!n.isSeq()) return bad(node, "expected a sequence of numbers");
    std::vector<double> out;
    for (int i = 0; i < static_cast<int>(n.size()); ++i) {
      auto v = number(n[i], node + "[" + std::to_string(i) + "]");
      if (!v) return Error{v.error()};
      out.push_back(v.value());
    }
    if (expected_size >= 0 && static_cast<int>(out.size()) != expected_size)
      return bad(node, "expected " + std::to_string(expected_size) + " numbers, got " +
                           std::to_string(out.size()));
    return out;
  }
  Result<Eigen::Vector3d> vec3(const cv::FileNode& n, const std::string& node) const {
    auto v = doubles(n, node, 3);
    if (!v) return Error{v.error()};
    return Eigen::Vector3d(v.value()[0], v.value()[1], v.value()[2]);
  }
  Result<std::vector<std::string>> strings(const cv::FileNode& n, const std::string& node) const {
    if (n.empty() || n.isNone()) return missing(node);
    if (!n.isSeq()) return bad(node, "expected a sequence of strings");
    std::vector<std::string> out;
    for (int i = 0; i < static_cast<int>(n.size()); ++i) {
      if (!n[i].isString()) return bad(node + "[" + std::to_string(i) + "]", "expected a string");
      out.push_back(static_cast<std::string>(n[i]));
    }
    return out;
  }
  Result<cv::Mat> matrix(const cv::FileNode& n, const std::string& node) const {
    if (n.empty() || n.isNone()) return missing(node);
    if (!n.isMap() || n["rows"].empty() || n["cols"].empty() || n["data"].empty())
      return bad(node, "expected an !!opencv-matrix (rows, cols, dt, data)");
    cv::Mat m;
    try {
      n >> m;
    } catch (const cv::Exception& e) {
      return bad(node, "malformed matrix: " + e.err);
    }
    if (m.empty() || m.channels() != 1) return bad(node, "malformed matrix");
    // An integer matrix (dt: i, u, ...) would have truncated every value.
    if (m.depth() != CV_64F && m.depth() != CV_32F)
      return bad(node,
                 "dt must be d (double) or f (float): an integer matrix truncates its values");
    cv::Mat d;
    m.convertTo(d, CV_64F);
    for (int r = 0; r < d.rows; ++r)
      for (int c = 0; c < d.cols; ++c)
        if (!std::isfinite(d.at<double>(r, c))) return bad(node, "contains a non-finite value");
    return d;
  }
};

std::string shape(const cv::Mat& m) {
  return std::to_string(m.rows) + "x" + std::to_string(m.cols);
}

// The nodes an axis file adds to the camera and provenance.
void writeAxisNodes(cv::FileStorage& fs, const CalibrationFile& f) {
  fs.writeComment(
      "p_out (Dong 2015 eqs. 14-15): X_w = Rz(theta) (R_wt X_t + (t, 0, 0)), "
      "X_cam = R_cw X_w + T_cw; Z_w = axis, oriented by axis_direction_rule");
  fs << "axis"
     << "{";
  writeVec3(fs, "rvec_world_from_target", f.axis.rvec_world_from_target);
  writeVec3(fs, "rvec_cam_from_world", f.axis.rvec_cam_from_world);
  fs << "t_mm" << f.axis.t_mm;
  writeVec3(fs, "T_cam_from_world", f.axis.T_cam_from_world);
  writeVec3(fs, "direction_in_camera", f.axis.axisDirectionInCamera());
  writeVec3(fs, "point_in_camera", f.axis.axisPointInCamera());
  fs << "}";
  writeDoubles(fs, "frame_angles_deg", f.frame_angles_deg);
  writeDoubles(fs, "frame_angle_stddev_deg", f.frame_angle_stddev_deg);
  fs.writeComment(
      "the sign rule that oriented the axis (README, \"The sign of the angle\"): "
      "towards_camera, up_in_image or right_in_image; reversed 1 = against the rule on purpose");
  fs << "axis_direction_rule" << vision::axisDirectionRuleName(f.direction_rule);
  fs << "axis_direction_reversed" << (f.direction_reversed ? 1 : 0);
  fs.writeComment(
      "covariance of [fx fy cx cy k1 k2 p1 p2 k3, p_out (10)]: px, mm, rad; propagated into "
      "every angle's sigma (all zero: an exact model, e.g. a simulation's truth)");
  cv::Mat C(19, 19, CV_64F);
  for (int r = 0; r < 19; ++r)
    for (int c = 0; c < 19; ++c) C.at<double>(r, c) = f.covariance(r, c);
  fs << "covariance" << C;
}

}  // namespace

std::string isoTimeNowUtc() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string calibrationFileText(const CalibrationFile& f) {
  cv::FileStorage fs(
      ".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  const auto& p = f.provenance;
  fs.writeComment(f.has_axis ? "gonio single-axis calibration (Dong 2015): camera, target, axis"
                             : "gonio camera calibration (intrinsics)");
  fs << "kind" << (f.has_axis ? "axis" : "intrinsics");
  fs << "calibration_time" << orUnknown(p.calibration_time);
  fs << "gonio_version" << (p.gonio_version.empty() ? std::string(GONIO_VERSION) : p.gonio_version);
  fs << "source" << orUnknown(p.source);
  fs << "image_width" << f.camera.width;
  fs << "image_height" << f.camera.height;
  const cv::Mat K =
      (cv::Mat_<double>(3, 3) << f.camera.fx, 0, f.camera.cx, 0, f.camera.fy, f.camera.cy, 0, 0, 1);
  fs << "camera_matrix" << K;
  cv::Mat D(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) D.at<double>(0, i) = f.camera.dist[i];
  fs.writeComment("k1, k2, p1, p2, k3");
  fs << "distortion_coefficients" << D;
  fs << "rms_px" << p.rms_px;
  fs << "loss" << vision::robustLossName(p.loss.type);
  fs << "loss_scale_px" << p.loss.scale_px;
  fs << "intrinsics_source" << orUnknown(p.intrinsics_source);
  fs << "nframes" << static_cast<int>(p.frames.size());
  writeStrings(fs, "frames", p.frames);
  writeDoubles(fs, "per_view_rms_px", p.per_view_rms_px);
  fs.writeComment("1-sigma of each intrinsic parameter; 0 = held fixed");
  fs << "intrinsics_stddev"
     << "{";
  for (int i = 0; i < vision::CameraIntrinsics::kNumParams; ++i)
    fs << kStddevNames[i] << p.intrinsics_stddev[i];
  fs << "}";
  writeStrings(fs, "warnings", p.warnings);
  if (f.has_target || f.has_axis) {
    fs << "target"
       << "{";
    fs << "type" << targetTypeName(f.target.type) << "cols" << f.target.cols << "rows"
       << f.target.rows << "square_mm" << f.target.square_mm;
    fs << "}";
  }
  if (f.has_axis) writeAxisNodes(fs, f);
  fs.writeComment("required last node: a file without it is incomplete and refused");
  fs << kEndNode << kEndValue;
  return fs.releaseAndGetString();
}

Status writeCalibrationFile(const std::string& path, const CalibrationFile& file) {
  std::string text;
  try {
    text = calibrationFileText(file);
  } catch (const cv::Exception& e) {
    return Error{path + ": cannot write: " + e.err};
  }
  return writeFileAtomically(path, text);
}

namespace {

std::string incompleteMessage(const Reader& r, bool axis, const std::string& what) {
  return r.path + ": incomplete calibration file: " + what +
         " (the file was cut short, or written by an older gonio; run gonio calibrate " +
         (axis ? "axis" : "intrinsics") + " again)";
}

// A gonio file (it has `kind`) ends with the end marker and a newline: a file
// cut at any byte lacks one or the other, whatever OpenCV made of the rest.
Status checkComplete(const cv::FileNode& root, const std::string& text, const Reader& r) {
  const bool gonio_file = !root["kind"].empty() || !root["axis"].empty();
  if (!gonio_file) return okStatus();  // e.g. OpenCV's calibration sample
  const cv::FileNode end = root[kEndNode];
  const bool marker = end.isString() && static_cast<std::string>(end) == kEndValue;
  if (marker && !text.empty() && text.back() == '\n') return okStatus();
  const bool axis = !root["axis"].empty() ||
                    (root["kind"].isString() && static_cast<std::string>(root["kind"]) == "axis");
  return Error{incompleteMessage(
      r, axis,
      marker ? std::string("no newline after the end marker")
             : "missing node '" + std::string(kEndNode) + ": " + kEndValue + "'")};
}

Status readCamera(const cv::FileNode& root, const Reader& r, vision::CameraIntrinsics* cam) {
  auto w = r.integer(root["image_width"], "image_width");
  if (!w) return Error{w.error()};
  auto h = r.integer(root["image_height"], "image_height");
  if (!h) return Error{h.error()};
  if (w.value() <= 0) return r.bad("image_width", "must be positive");
  if (h.value() <= 0) return r.bad("image_height", "must be positive");
  cam->width = w.value();
  cam->height = h.value();

  auto K = r.matrix(root["camera_matrix"], "camera_matrix");
  if (!K) return Error{K.error()};
  const cv::Mat& k = K.value();
  if (k.rows != 3 || k.cols != 3) return r.bad("camera_matrix", "expected 3x3, got " + shape(k));
  if (k.at<double>(0, 1) != 0 || k.at<double>(1, 0) != 0 || k.at<double>(2, 0) != 0 ||
      k.at<double>(2, 1) != 0 || k.at<double>(2, 2) != 1)
    return r.bad("camera_matrix", "expected [fx 0 cx; 0 fy cy; 0 0 1] (no skew)");
  cam->fx = k.at<double>(0, 0);
  cam->fy = k.at<double>(1, 1);
  cam->cx = k.at<double>(0, 2);
  cam->cy = k.at<double>(1, 2);
  if (!(cam->fx > 0) || !(cam->fy > 0))
    return r.bad("camera_matrix", "focal lengths fx, fy must be positive");

  auto D = r.matrix(root["distortion_coefficients"], "distortion_coefficients");
  if (!D) return Error{D.error()};
  if (!((D->rows == 1 && D->cols == 5) || (D->rows == 5 && D->cols == 1)))
    return r.bad("distortion_coefficients",
                 "expected 1x5 (k1 k2 p1 p2 k3), got " + shape(D.value()));
  for (int i = 0; i < 5; ++i)
    cam->dist[i] = D->at<double>(D->rows == 1 ? 0 : i, D->rows == 1 ? i : 0);
  return okStatus();
}

// Provenance: optional (plain OpenCV files lack it), checked when present.
Status readProvenanceStrings(const cv::FileNode& root, const Reader& r, CalibrationProvenance* p) {
  for (auto [key, out] :
       {std::pair{"calibration_time", &p->calibration_time},
        std::pair{"gonio_version", &p->gonio_version}, std::pair{"source", &p->source},
        std::pair{"intrinsics_source", &p->intrinsics_source}}) {
    if (root[key].empty() || root[key].isNone()) continue;
    auto s = r.string(root[key], key);
    if (!s) return Error{s.error()};
    *out = s.value();
  }
  if (!root["warnings"].empty()) {
    auto v = r.strings(root["warnings"], "warnings");
    if (!v) return Error{v.error()};
    p->warnings = v.value();
  }
  if (!root["frames"].empty()) {
    auto v = r.strings(root["frames"], "frames");
    if (!v) return Error{v.error()};
    p->frames = v.value();
  }
  return okStatus();
}

Status readProvenanceNumbers(const cv::FileNode& root, const Reader& r, CalibrationProvenance* p) {
  for (const char* key : {"rms_px", "avg_reprojection_error"}) {  // the latter: OpenCV's sample
    if (root[key].empty()) continue;
    auto v = r.number(root[key], key);
    if (!v) return Error{v.error()};
    p->rms_px = v.value();
    break;
  }
  if (!root["loss"].empty()) {
    auto s = r.string(root["loss"], "loss");
    if (!s) return Error{s.error()};
    auto t = vision::parseRobustLossType(s.value());
    if (!t) return r.bad("loss", "unknown loss '" + s.value() + "' (none, huber, cauchy, welsch)");
    p->loss.type = *t;
  }
  if (!root["loss_scale_px"].empty()) {
    auto v = r.number(root["loss_scale_px"], "loss_scale_px");
    if (!v) return Error{v.error()};
    p->loss.scale_px = v.value();
  }
  if (!root["per_view_rms_px"].empty()) {
    auto v = r.doubles(root["per_view_rms_px"], "per_view_rms_px");
    if (!v) return Error{v.error()};
    if (!v->empty() && v->size() != p->frames.size())
      return r.bad("per_view_rms_px", "expected one value per frame (" +
                                          std::to_string(p->frames.size()) + "), got " +
                                          std::to_string(v->size()));
    p->per_view_rms_px = v.value();
  }
  if (const cv::FileNode sd = root["intrinsics_stddev"]; !sd.empty()) {
    if (!sd.isMap()) return r.bad("intrinsics_stddev", "expected a map fx, fy, cx, ...");
    for (int i = 0; i < vision::CameraIntrinsics::kNumParams; ++i) {
      const std::string key = std::string("intrinsics_stddev/") + kStddevNames[i];
      auto v = r.spread(sd[kStddevNames[i]], key);
      if (!v) return Error{v.error()};
      p->intrinsics_stddev[i] = v.value();
    }
  }
  return okStatus();
}

Status readTarget(const cv::FileNode& t, const Reader& r, vision::Target* target) {
  if (!t.isMap()) return r.bad("target", "expected a map type, cols, rows, square_mm");
  auto type = r.string(t["type"], "target/type");
  if (!type) return Error{type.error()};
  if (type.value() != "checkerboard")
    return r.bad("target/type",
                 "unknown target type '" + type.value() + "' (supported: checkerboard)");
  auto cols = r.integer(t["cols"], "target/cols");
  if (!cols) return Error{cols.error()};
  auto rows = r.integer(t["rows"], "target/rows");
  if (!rows) return Error{rows.error()};
  auto sq = r.number(t["square_mm"], "target/square_mm");
  if (!sq) return Error{sq.error()};
  target->cols = cols.value();
  target->rows = rows.value();
  target->square_mm = sq.value();
  if (const std::string why = target->validate(); !why.empty()) return r.bad("target", why);
  return okStatus();
}

Status readAxisModel(const cv::FileNode& a, const Reader& r, vision::AxisModel* axis) {
  if (!a.isMap()) return r.bad("axis", "expected a map (rvec_world_from_target, ...)");
  auto rwt = r.vec3(a["rvec_world_from_target"], "axis/rvec_world_from_target");
  if (!rwt) return Error{rwt.error()};
  auto rcw = r.vec3(a["rvec_cam_from_world"], "axis/rvec_cam_from_world");
  if (!rcw) return Error{rcw.error()};
  auto t = r.number(a["t_mm"], "axis/t_mm");
  if (!t) return Error{t.error()};
  auto T = r.vec3(a["T_cam_from_world"], "axis/T_cam_from_world");
  if (!T) return Error{T.error()};
  axis->rvec_world_from_target = rwt.value();
  axis->rvec_cam_from_world = rcw.value();
  axis->t_mm = t.value();
  axis->T_cam_from_world = T.value();
  // The derived nodes are for people; if present they must agree (a hand
  // edit of one but not the other is caught here).
  if (!a["direction_in_camera"].empty()) {
    auto d = r.vec3(a["direction_in_camera"], "axis/direction_in_camera");
    if (!d) return Error{d.error()};
    if ((d.value() - axis->axisDirectionInCamera()).norm() > 1e-6)
      return r.bad("axis/direction_in_camera", "disagrees with axis/rvec_cam_from_world");
  }
  if (!a["point_in_camera"].empty()) {
    auto d = r.vec3(a["point_in_camera"], "axis/point_in_camera");
    if (!d) return Error{d.error()};
    if ((d.value() - axis->axisPointInCamera()).norm() > 1e-6)
      return r.bad("axis/point_in_camera", "disagrees with axis/T_cam_from_world");
  }
  return okStatus();
}

// The sign rule's record: the rule's name, whether it was reversed on
// purpose, and the axis direction must agree with both.
Status readDirectionRule(const cv::FileNode& root, const Reader& r, CalibrationFile* f) {
  auto name = r.string(root["axis_direction_rule"], "axis_direction_rule");
  if (!name) return Error{name.error()};
  auto rule = vision::parseAxisDirectionRule(name.value());
  if (!rule)
    return r.bad("axis_direction_rule", "unknown rule '" + name.value() +
                                            "' (towards_camera, up_in_image, right_in_image)");
  auto rev = r.integer(root["axis_direction_reversed"], "axis_direction_reversed");
  if (!rev) return Error{rev.error()};
  if (rev.value() != 0 && rev.value() != 1)
    return r.bad("axis_direction_reversed", "must be 0 or 1");
  f->direction_rule = *rule;
  f->direction_reversed = rev.value() == 1;
  if (vision::followsAxisDirectionRule(f->axis.axisDirectionInCamera(), *rule) ==
      f->direction_reversed)
    return r.bad("axis_direction_rule",
                 name.value() + (f->direction_reversed ? ", reversed," : "") +
                     " disagrees with axis/rvec_cam_from_world (the axis points the other way)");
  return okStatus();
}

Status readCovariance(const cv::FileNode& cn, const Reader& r, Eigen::Matrix<double, 19, 19>* out) {
  if (cn.empty() || cn.isNone()) return r.missing("covariance");
  cv::Mat C;
  try {
    cn >> C;
  } catch (const cv::Exception&) {
    return r.bad("covariance", "expected a 19x19 matrix");
  }
  if (C.rows != 19 || C.cols != 19 || C.type() != CV_64F)
    return r.bad("covariance", "expected a 19x19 matrix of doubles");
  for (int i = 0; i < 19; ++i)
    for (int j = 0; j < 19; ++j) {
      // +inf only as a variance: a parameter the views do not determine.
      const double v = C.at<double>(i, j);
      if (!std::isfinite(v) && !(i == j && v > 0))
        return r.bad("covariance", "has a value that is not finite (only a variance may be .Inf)");
      (*out)(i, j) = v;
    }
  for (int i = 0; i < 19; ++i)
    if ((*out)(i, i) < 0) return r.bad("covariance", "has a negative variance");
  return okStatus();
}

// Everything an axis file adds; all of it is required.
Status readAxisNodes(const cv::FileNode& root, const Reader& r, CalibrationFile* f) {
  if (auto st = readAxisModel(root["axis"], r, &f->axis); !st) return st;
  if (!f->has_target) return r.missing("target");
  if (auto st = readDirectionRule(root, r, f); !st) return st;
  const size_t nframes = f->provenance.frames.size();
  auto ang = r.doubles(root["frame_angles_deg"], "frame_angles_deg");
  if (!ang) return Error{ang.error()};
  if (ang->size() != nframes)
    return r.bad("frame_angles_deg", "expected one angle per frame (" + std::to_string(nframes) +
                                         "), got " + std::to_string(ang->size()));
  f->frame_angles_deg = ang.value();
  if (!root["frame_angle_stddev_deg"].empty()) {
    const cv::FileNode sn = root["frame_angle_stddev_deg"];
    if (!sn.isSeq()) return r.bad("frame_angle_stddev_deg", "expected a sequence of numbers");
    if (sn.size() != 0 && sn.size() != nframes)
      return r.bad("frame_angle_stddev_deg", "expected one value per frame");
    for (int i = 0; i < static_cast<int>(sn.size()); ++i) {
      auto v = r.spread(sn[i], "frame_angle_stddev_deg[" + std::to_string(i) + "]");
      if (!v) return Error{v.error()};
      f->frame_angle_stddev_deg.push_back(v.value());
    }
  }
  if (auto st = readCovariance(root["covariance"], r, &f->covariance); !st) return st;
  f->has_axis = true;
  return okStatus();
}

// OpenCV 4.6's YAML parser puts its message, "(LINE): what", in the
// exception's `func` and its own function name in `err` (persistence.cpp
// parseError swaps them); either way the user gets "path:LINE: what".
std::string parseErrorText(const std::string& path, const cv::Exception& e) {
  for (const std::string& s : {e.func, e.err}) {
    int line = 0, used = 0;
    if (std::sscanf(s.c_str(), "(%d): %n", &line, &used) == 1 && used > 0)
      return path + ":" + std::to_string(line) +
             ": not a valid OpenCV YAML file: " + s.substr(static_cast<size_t>(used));
  }
  std::string msg = e.err;
  for (char& c : msg)
    if (c == '\n') c = ' ';
  return path + ": not a valid OpenCV YAML file: " + msg;
}

Result<cv::FileNode> openRoot(const std::string& path, const std::string& text,
                              cv::FileStorage* fs) {
  try {
    fs->open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    return Error{parseErrorText(path, e)};
  }
  if (!fs->isOpened()) return Error{path + ": not a valid OpenCV YAML file"};
  const cv::FileNode root = fs->root();
  if (!root.isMap()) return Error{path + ": not a calibration file (expected a map of nodes)"};
  return root;
}

}  // namespace

Result<CalibrationFile> readCalibrationFile(const std::string& path) {
  auto text = readWholeFile(path);
  if (!text) return Error{text.error()};
  return parseCalibrationText(text.value(), path);
}

Result<CalibrationFile> parseCalibrationText(const std::string& text, const std::string& path) {
  const Reader r{path};
  cv::FileStorage fs;
  auto root = openRoot(path, text, &fs);
  if (!root) {
    // A gonio file cut inside a value often does not parse: say so plainly.
    if (text.find("\nkind: ") != std::string::npos &&
        text.find(std::string("\n") + kEndNode + ": ") == std::string::npos)
      return Error{
          incompleteMessage(r, text.find("\nkind: axis") != std::string::npos,
                            "missing node '" + std::string(kEndNode) + ": " + kEndValue + "'")};
    return Error{root.error()};
  }
  if (auto st = checkComplete(root.value(), text, r); !st) return Error{st.error()};
  CalibrationFile f;
  if (auto st = readCamera(root.value(), r, &f.camera); !st) return Error{st.error()};
  if (auto st = readProvenanceStrings(root.value(), r, &f.provenance); !st)
    return Error{st.error()};
  if (auto st = readProvenanceNumbers(root.value(), r, &f.provenance); !st)
    return Error{st.error()};
  if (const cv::FileNode t = root.value()["target"]; !t.empty()) {
    if (auto st = readTarget(t, r, &f.target); !st) return Error{st.error()};
    f.has_target = true;
  }
  const cv::FileNode kind = root.value()["kind"];
  const bool says_axis = kind.isString() && static_cast<std::string>(kind) == "axis";
  if (says_axis && root.value()["axis"].empty()) return r.missing("axis");
  if (!root.value()["axis"].empty())
    if (auto st = readAxisNodes(root.value(), r, &f); !st) return Error{st.error()};
  return f;
}

Result<CalibrationFile> readAxisCalibrationFile(const std::string& path) {
  auto f = readCalibrationFile(path);
  if (!f) return f;
  if (!f->has_axis)
    return Error{path +
                 ": missing node 'axis' (an intrinsics-only calibration; make an axis "
                 "calibration with gonio calibrate axis)"};
  return f;
}

}  // namespace gonio::io
