// Calibration files: OpenCV cv::FileStorage YAML. The camera nodes are those
// OpenCV's calibration sample writes, so other tools read them unchanged:
//   image_width, image_height          int
//   camera_matrix                      !!opencv-matrix 3x3 [fx 0 cx; 0 fy cy; 0 0 1]
//   distortion_coefficients            !!opencv-matrix 1x5 k1 k2 p1 p2 k3 (5x1 also read)
// Provenance (written always, read when present):
//   kind                 "intrinsics" | "axis"
//   calibration_time     ISO 8601 UTC, e.g. "2026-12-13T06:16:26Z"
//   gonio_version, source (the images folder or points file)
//   rms_px               overall reprojection RMS, pixels
//   loss, loss_scale_px  robust loss of the bundle adjustment
//   frames               sequence of frame names used, in order
//   per_view_rms_px      sequence, one per frame
//   intrinsics_stddev    map fx fy cx cy k1 k2 p1 p2 k3 (1-sigma; 0 = held fixed)
//   intrinsics_source    "images" | "given" | "given, refined" | "sequence"
//   warnings             sequence of strings
// Axis files add (all required by readAxisCalibrationFile):
//   target               map type, cols, rows, square_mm
//   axis                 map rvec_world_from_target [3], rvec_cam_from_world [3],
//                        t_mm, T_cam_from_world [3] (mm) = p_out (axis_model.h);
//                        direction_in_camera [3] and point_in_camera [3] (mm)
//                        are written for people and checked on reading
//   frame_angles_deg     sequence, one per frame (reference = 0)
//   frame_angle_stddev_deg  sequence, one per frame (may be empty)
//   axis_direction_rule  "towards_camera" | "up_in_image" | "right_in_image":
//                        the sign rule of axis_model.h that oriented the axis
//   axis_direction_reversed  0 | 1: 1 = against the rule on purpose
//   covariance           !!opencv-matrix 19x19 (see CalibrationFile)
// Every file gonio writes (it has `kind`) ends with the node
//   end_of_calibration   "complete"
// and a newline; a file without them was cut short and is refused, whatever
// else it holds. An axis file is self-contained: it is all `gonio measure`
// needs. Readers check every node (present, type, shape, finite) and name
// file and node.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "gonio/io/result.h"
#include "gonio/vision/axis_model.h"
#include "gonio/vision/robust_loss.h"

namespace gonio::io {

struct CalibrationProvenance {
  std::string calibration_time;  // ISO 8601 UTC
  std::string gonio_version;
  std::string source;
  double rms_px = 0;
  vision::RobustLossOptions loss;
  std::vector<std::string> frames;
  std::vector<double> per_view_rms_px;  // empty or one per frame
  std::array<double, vision::CameraIntrinsics::kNumParams> intrinsics_stddev{};
  std::string intrinsics_source;
  std::vector<std::string> warnings;
};

struct CalibrationFile {
  vision::CameraIntrinsics camera;
  CalibrationProvenance provenance;
  bool has_target = false;  // intrinsics files carry the target too when known
  vision::Target target;
  bool has_axis = false;
  vision::AxisModel axis;
  std::vector<double> frame_angles_deg;        // axis files: one per provenance.frames
  std::vector<double> frame_angle_stddev_deg;  // axis files: empty or one per frame
  // axis files: the sign rule that oriented the axis (axis_model.h), and
  // whether it was reversed on purpose (calibrate axis --direction reverse).
  vision::AxisDirectionRule direction_rule = vision::AxisDirectionRule::kTowardsCamera;
  bool direction_reversed = false;
  // axis files: covariance of [intrinsics (9), p_out (10)] from the bundle
  // adjustment (node `covariance`, 19x19, required; all zero for an exact
  // model). The angle estimator propagates it into every angle's sigma.
  Eigen::Matrix<double, 19, 19> covariance = Eigen::Matrix<double, 19, 19>::Zero();

  vision::AxisCalibration axisCalibration() const {
    vision::AxisCalibration c{camera, target, axis};
    c.covariance = covariance;
    c.rms_px = provenance.rms_px;
    return c;
  }
};

// Current UTC time as ISO 8601 ("2026-12-13T06:16:26Z").
std::string isoTimeNowUtc();

std::string calibrationFileText(const CalibrationFile& file);
Status writeCalibrationFile(const std::string& path, const CalibrationFile& file);

// Reads the camera (and whatever else is present) from an intrinsics or an
// axis file, or from a plain OpenCV sample calibration.
Result<CalibrationFile> readCalibrationFile(const std::string& path);
// The same from the file's text; `path` names it in messages.
Result<CalibrationFile> parseCalibrationText(const std::string& text, const std::string& path);
// As readCalibrationFile, and the axis nodes must be there.
Result<CalibrationFile> readAxisCalibrationFile(const std::string& path);

}  // namespace gonio::io
