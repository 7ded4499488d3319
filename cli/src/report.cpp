#include "gonio/cli/report.h"

#include <cmath>
#include <cstdio>
#include <set>
#include <unordered_map>

namespace gonio::cli {

using namespace io;  // the file formats (gonio/io) are this layer's vocabulary

AccuracyReport compareToTruth(const std::vector<TruthRow>& truth,
                              const std::vector<AngleRow>& angles, double wrong_deg) {
  AccuracyReport rep;
  rep.wrong_deg = wrong_deg;
  std::unordered_map<std::string, const AngleRow*> by_frame;
  for (const auto& a : angles) by_frame[a.frame] = &a;
  std::set<std::string> truth_frames;
  bool grouped = false;
  for (const auto& t : truth) {
    truth_frames.insert(t.frame);
    grouped = grouped || t.occluded.has_value();
  }
  for (const auto& a : angles)
    if (!truth_frames.count(a.frame)) rep.unknown_frames.push_back(a.frame);

  std::vector<AccuracyRow> rows(3);
  rows[0].label = "unoccluded";
  rows[1].label = "occluded";
  rows[2].label = "all";
  std::vector<double> sum_sq(3, 0.0);
  for (const auto& t : truth) {
    std::vector<int> groups = {2};
    if (grouped) groups.push_back(t.occluded.value_or(false) ? 1 : 0);
    const auto it = by_frame.find(t.frame);
    for (int g : groups) {
      AccuracyRow& r = rows[g];
      ++r.frames;
      if (it == by_frame.end()) {
        ++r.not_answered["missing"];
        continue;
      }
      const AngleRow& a = *it->second;
      if (a.status != "ok" || !a.angle_deg) {
        ++r.not_answered[a.status];
        continue;
      }
      ++r.answered;
      const double err = std::abs(wrapDeg(*a.angle_deg - t.angle_deg));
      r.max_abs_error_deg = std::max(r.max_abs_error_deg, err);
      sum_sq[g] += err * err;
      if (err > wrong_deg) ++r.ok_but_wrong;
    }
  }
  for (int g = 0; g < 3; ++g)
    if (rows[g].answered > 0) rows[g].rms_error_deg = std::sqrt(sum_sq[g] / rows[g].answered);
  if (grouped) {
    rep.rows = rows;
  } else {
    rep.rows = {rows[2]};
  }
  return rep;
}

std::string formatAccuracyTable(const AccuracyReport& rep) {
  std::string s;
  char buf[256];
  std::snprintf(buf, sizeof buf, "%-11s %7s %9s %9s %12s %12s %13s\n", "frames", "total",
                "answered", "fraction", "max_err_deg", "rms_err_deg", "ok_but_wrong");
  s += buf;
  for (const auto& r : rep.rows) {
    const double frac = r.frames ? 100.0 * r.answered / r.frames : 0.0;
    if (r.answered > 0)
      std::snprintf(buf, sizeof buf, "%-11s %7d %9d %8.1f%% %12.4f %12.4f %13d\n", r.label.c_str(),
                    r.frames, r.answered, frac, r.max_abs_error_deg, r.rms_error_deg,
                    r.ok_but_wrong);
    else
      std::snprintf(buf, sizeof buf, "%-11s %7d %9d %8.1f%% %12s %12s %13d\n", r.label.c_str(),
                    r.frames, r.answered, frac, "-", "-", r.ok_but_wrong);
    s += buf;
  }
  std::snprintf(buf, sizeof buf, "(ok_but_wrong: status ok with |error| > %g deg)\n",
                rep.wrong_deg);
  s += buf;
  const AccuracyRow& all = rep.rows.back();
  if (!all.not_answered.empty()) {
    s += "not answered:";
    for (const auto& [status, n] : all.not_answered) s += " " + status + " " + std::to_string(n);
    s += "\n";
  }
  if (!rep.unknown_frames.empty())
    s += "frames not in the truth (ignored): " + std::to_string(rep.unknown_frames.size()) + "\n";
  return s;
}

}  // namespace gonio::cli
