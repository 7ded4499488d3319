// The CSV files of the command line. Plain comma-separated values, no quoting
// (frame names must not contain commas, quotes or line breaks), surrounding
// blanks trimmed, CRLF and a UTF-8 byte-order mark accepted, blank lines
// skipped. Errors name file:line.
//
// Points CSV   header `frame,u,v,id` (these four first, in this order; further
//              columns are allowed and ignored, so a detector may add e.g.
//              `strength`). u, v in pixels; id = target point id, empty when
//              unknown. Frames are returned in the order of their first row;
//              a frame's rows need not be contiguous. Calibration input must
//              be labeled (every id given, no id twice in a frame); measurement
//              input is unlabeled (ids, if given, are ignored).
// ANGLES.csv   header `frame,angle_deg,sigma_deg,status,points,rms_px`; status is
//              `ok` or one word (vision::angleStatusName, or `no_target` when no
//              corner was found); angle_deg and sigma_deg are empty unless ok;
//              angle in (-180, 180] degrees; rms_px empty when points = 0.
// truth.csv    header `frame,angle_deg` and optionally `occluded` (0/1), as
//              written by `gonio simulate`; extra columns ignored.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "gonio/io/result.h"
#include "gonio/vision/angle_estimator.h"
#include "gonio/vision/target.h"

namespace gonio::io {

struct PointsFrame {
  std::string name;
  std::vector<Eigen::Vector2d> uv;  // pixels
  std::vector<int> ids;             // per point; -1 = unknown
  std::vector<int> lines;           // per point: 1-based line in the file, for messages
};

// With `target`, ids must be < target->numPoints().
Result<std::vector<PointsFrame>> readPointsCsv(const std::string& path,
                                               const vision::Target* target = nullptr);
std::string pointsCsvText(const std::vector<PointsFrame>& frames);
Status writePointsCsv(const std::string& path, const std::vector<PointsFrame>& frames);

struct AngleRow {
  std::string frame;
  std::optional<double> angle_deg;  // only when status == "ok"
  std::optional<double> sigma_deg;  // only when status == "ok"
  std::string status = "ok";
  int points = 0;
  std::optional<double> rms_px;
};

// Converts an estimate (radians) to a row (degrees, wrapped to (-180, 180]).
AngleRow angleRowFromResult(const std::string& frame, const vision::AngleResult& result);
// Wraps degrees to (-180, 180].
double wrapDeg(double angle_deg);

std::string anglesCsvText(const std::vector<AngleRow>& rows);
Status writeAnglesCsv(const std::string& path, const std::vector<AngleRow>& rows);
Result<std::vector<AngleRow>> readAnglesCsv(const std::string& path);

struct TruthRow {
  std::string frame;
  double angle_deg = 0;
  std::optional<bool> occluded;
};
std::string truthCsvText(const std::vector<TruthRow>& rows);
Result<std::vector<TruthRow>> readTruthCsv(const std::string& path);

}  // namespace gonio::io
