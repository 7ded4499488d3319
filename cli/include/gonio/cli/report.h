// Accuracy of measured angles against the truth (`gonio report`).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "gonio/io/csv_files.h"

namespace gonio::cli {

struct AccuracyRow {
  std::string label;             // "unoccluded", "occluded", "all"
  int frames = 0;                // truth frames in this group
  int answered = 0;              // status ok
  double max_abs_error_deg = 0;  // over the answered frames
  double rms_error_deg = 0;
  int ok_but_wrong = 0;                     // answered with |error| > wrong_deg
  std::map<std::string, int> not_answered;  // status -> count ("missing" if absent)
};

struct AccuracyReport {
  std::vector<AccuracyRow> rows;
  double wrong_deg = 0.5;
  std::vector<std::string> unknown_frames;  // in the angles but not in the truth
};

// Errors wrapped over the circle. Groups by `occluded` when the truth has it.
AccuracyReport compareToTruth(const std::vector<io::TruthRow>& truth,
                              const std::vector<io::AngleRow>& angles, double wrong_deg = 0.5);
std::string formatAccuracyTable(const AccuracyReport& report);

}  // namespace gonio::cli
