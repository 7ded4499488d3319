#include "gonio/io/csv_files.h"

#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include "gonio/io/atomic_file.h"

namespace gonio::io {

namespace {

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return {};
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

std::vector<std::string> splitFields(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(trim(cur));
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  out.push_back(trim(cur));
  return out;
}

// Lines of the file with their 1-based numbers; CR stripped, blank lines skipped.
struct CsvLine {
  int number;
  std::vector<std::string> fields;
};

Result<std::vector<CsvLine>> csvLines(const std::string& path) {
  auto text = readWholeFile(path);
  if (!text) return Error{text.error()};
  std::vector<CsvLine> out;
  // A UTF-8 byte-order mark (spreadsheets write one) is not part of the header.
  if (text->rfind("\xEF\xBB\xBF", 0) == 0) text->erase(0, 3);
  std::istringstream in(text.value());
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (trim(line).empty()) continue;
    out.push_back({n, splitFields(line)});
  }
  return out;
}

std::string joinNames(const std::vector<std::string>& v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + v[i];
  return s;
}

// A field as a message may quote it: printable, and short (a binary file
// read as CSV must not put control bytes or a megabyte on the terminal).
std::string shown(const std::string& field) {
  constexpr size_t kMax = 40;
  std::string out;
  for (size_t i = 0; i < field.size() && i < kMax; ++i) {
    const unsigned char c = static_cast<unsigned char>(field[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      char hex[5];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    }
  }
  if (field.size() > kMax) out += "... (" + std::to_string(field.size()) + " bytes)";
  return out;
}

// Header check: the first columns must be `expected`, in order.
Status checkHeader(const std::string& path, const std::vector<CsvLine>& lines,
                   const std::vector<std::string>& expected) {
  if (lines.empty())
    return Error{path + ": empty file (expected the header " + joinNames(expected) + ")"};
  const auto& h = lines[0].fields;
  for (size_t i = 0; i < expected.size(); ++i) {
    if (i >= h.size())
      return Error{path + ":" + std::to_string(lines[0].number) + ": header lacks column '" +
                   expected[i] + "' (expected " + joinNames(expected) + ")"};
    if (h[i] != expected[i])
      return Error{path + ":" + std::to_string(lines[0].number) + ": column " +
                   std::to_string(i + 1) + " is '" + shown(h[i]) + "', expected '" + expected[i] +
                   "' (header must start " + joinNames(expected) + ")"};
  }
  return okStatus();
}

bool parseDouble(const std::string& s, double* v) {
  if (s.empty()) return false;
  char* end = nullptr;
  *v = std::strtod(s.c_str(), &end);
  return *end == '\0' && std::isfinite(*v);
}

bool parseInt(const std::string& s, long* v) {
  if (s.empty()) return false;
  char* end = nullptr;
  *v = std::strtol(s.c_str(), &end, 10);
  return *end == '\0';
}

std::string where(const std::string& path, int line) {
  return path + ":" + std::to_string(line) + ": ";
}

std::string fmt(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

}  // namespace

Result<std::vector<PointsFrame>> readPointsCsv(const std::string& path,
                                               const vision::Target* target) {
  auto lines = csvLines(path);
  if (!lines) return Error{lines.error()};
  if (auto st = checkHeader(path, lines.value(), {"frame", "u", "v", "id"}); !st)
    return Error{st.error()};
  const size_t ncols = lines->at(0).fields.size();
  std::vector<PointsFrame> frames;
  std::map<std::string, size_t> index;
  std::vector<std::set<int>> seen_ids;
  for (size_t i = 1; i < lines->size(); ++i) {
    const auto& [n, f] = lines->at(i);
    const std::string at = where(path, n);
    if (f.size() != ncols)
      return Error{at + "expected " + std::to_string(ncols) + " fields, got " +
                   std::to_string(f.size())};
    if (f[0].empty()) return Error{at + "empty frame name"};
    double u = 0, v = 0;
    if (!parseDouble(f[1], &u))
      return Error{at + "u is not a finite number: '" + shown(f[1]) + "'"};
    if (!parseDouble(f[2], &v))
      return Error{at + "v is not a finite number: '" + shown(f[2]) + "'"};
    int id = -1;
    if (!f[3].empty()) {
      long l = 0;
      if (!parseInt(f[3], &l) || l < 0)
        return Error{at + "id must be empty or a non-negative integer, got '" + shown(f[3]) + "'"};
      if (target && l >= target->numPoints())
        return Error{at + "id " + shown(f[3]) + " is out of range for a " +
                     std::to_string(target->cols) + "x" + std::to_string(target->rows) +
                     " target (0.." + std::to_string(target->numPoints() - 1) + ")"};
      id = static_cast<int>(l);
    }
    auto it = index.find(f[0]);
    if (it == index.end()) {
      it = index.emplace(f[0], frames.size()).first;
      frames.push_back({f[0], {}, {}, {}});
      seen_ids.emplace_back();
    }
    PointsFrame& fr = frames[it->second];
    if (id >= 0 && !seen_ids[it->second].insert(id).second)
      return Error{at + "id " + shown(f[3]) + " appears twice in frame '" + shown(f[0]) + "'"};
    fr.uv.emplace_back(u, v);
    fr.ids.push_back(id);
    fr.lines.push_back(n);
  }
  if (frames.empty()) return Error{path + ": no points (only a header)"};
  return frames;
}

std::string pointsCsvText(const std::vector<PointsFrame>& frames) {
  std::string s = "frame,u,v,id\n";
  for (const auto& f : frames)
    for (size_t k = 0; k < f.uv.size(); ++k) {
      s += f.name + "," + fmt(f.uv[k].x(), 4) + "," + fmt(f.uv[k].y(), 4) + ",";
      if (k < f.ids.size() && f.ids[k] >= 0) s += std::to_string(f.ids[k]);
      s += "\n";
    }
  return s;
}

Status writePointsCsv(const std::string& path, const std::vector<PointsFrame>& frames) {
  return writeFileAtomically(path, pointsCsvText(frames));
}

double wrapDeg(double a) {
  a = std::fmod(a, 360.0);
  if (a <= -180.0) a += 360.0;
  if (a > 180.0) a -= 360.0;
  return a;
}

AngleRow angleRowFromResult(const std::string& frame, const vision::AngleResult& r) {
  AngleRow row;
  row.frame = frame;
  row.status = vision::angleStatusName(r.status);
  row.points = r.points;
  if (r.points > 0 && std::isfinite(r.rms_px)) row.rms_px = r.rms_px;
  if (r.ok()) {
    row.angle_deg = wrapDeg(r.theta_rad * 180.0 / M_PI);
    row.sigma_deg = r.sigma_rad * 180.0 / M_PI;
  }
  return row;
}

std::string anglesCsvText(const std::vector<AngleRow>& rows) {
  std::string s = "frame,angle_deg,sigma_deg,status,points,rms_px\n";
  for (const auto& r : rows) {
    s += r.frame + ",";
    if (r.angle_deg) s += fmt(*r.angle_deg, 6);
    s += ",";
    if (r.sigma_deg) s += fmt(*r.sigma_deg, 6);
    s += "," + shown(r.status) + "," + std::to_string(r.points) + ",";
    if (r.rms_px) s += fmt(*r.rms_px, 4);
    s += "\n";
  }
  return s;
}

Status writeAnglesCsv(const std::string& path, const std::vector<AngleRow>& rows) {
  return writeFileAtomically(path, anglesCsvText(rows));
}

Result<std::vector<AngleRow>> readAnglesCsv(const std::string& path) {
  auto lines = csvLines(path);
  if (!lines) return Error{lines.error()};
  if (auto st =
          checkHeader(path, lines.value(), {"frame", "angle_deg", "sigma_deg", "status", "points"});
      !st)
    return Error{st.error()};
  const auto& header = lines->at(0).fields;
  const size_t ncols = header.size();
  const bool has_rms = ncols > 5 && header[5] == "rms_px";
  std::vector<AngleRow> rows;
  for (size_t i = 1; i < lines->size(); ++i) {
    const auto& [n, f] = lines->at(i);
    const std::string at = where(path, n);
    if (f.size() != ncols)
      return Error{at + "expected " + std::to_string(ncols) + " fields, got " +
                   std::to_string(f.size())};
    AngleRow r;
    r.frame = f[0];
    if (r.frame.empty()) return Error{at + "empty frame name"};
    r.status = f[3];
    if (r.status.empty() || r.status.find(' ') != std::string::npos)
      return Error{at + "status must be one word, got '" + shown(f[3]) + "'"};
    double v = 0;
    if (!f[1].empty()) {
      if (!parseDouble(f[1], &v))
        return Error{at + "angle_deg is not a number: '" + shown(f[1]) + "'"};
      if (!(v > -180.0 && v <= 180.0))
        return Error{at + "angle_deg " + shown(f[1]) + " is outside (-180, 180]"};
      r.angle_deg = v;
    }
    if (!f[2].empty()) {
      if (!parseDouble(f[2], &v) || v < 0)
        return Error{at + "sigma_deg is not a non-negative number: '" + shown(f[2]) + "'"};
      r.sigma_deg = v;
    }
    if (r.status == "ok" && !r.angle_deg) return Error{at + "status ok but no angle_deg"};
    if (r.status != "ok" && r.angle_deg)
      return Error{at + "angle_deg given but status is '" + shown(r.status) + "'"};
    long p = 0;
    if (!parseInt(f[4], &p) || p < 0)
      return Error{at + "points is not a non-negative integer: '" + shown(f[4]) + "'"};
    r.points = static_cast<int>(p);
    if (has_rms && !f[5].empty()) {
      if (!parseDouble(f[5], &v))
        return Error{at + "rms_px is not a number: '" + shown(f[5]) + "'"};
      r.rms_px = v;
    }
    rows.push_back(r);
  }
  return rows;
}

std::string truthCsvText(const std::vector<TruthRow>& rows) {
  std::string s = "frame,angle_deg,occluded\n";
  for (const auto& r : rows)
    s +=
        r.frame + "," + fmt(r.angle_deg, 9) + "," + (r.occluded.value_or(false) ? "1" : "0") + "\n";
  return s;
}

Result<std::vector<TruthRow>> readTruthCsv(const std::string& path) {
  auto lines = csvLines(path);
  if (!lines) return Error{lines.error()};
  if (auto st = checkHeader(path, lines.value(), {"frame", "angle_deg"}); !st)
    return Error{st.error()};
  const auto& header = lines->at(0).fields;
  int occ_col = -1;
  for (size_t i = 2; i < header.size(); ++i)
    if (header[i] == "occluded") occ_col = static_cast<int>(i);
  std::vector<TruthRow> rows;
  for (size_t i = 1; i < lines->size(); ++i) {
    const auto& [n, f] = lines->at(i);
    const std::string at = where(path, n);
    if (f.size() != header.size())
      return Error{at + "expected " + std::to_string(header.size()) + " fields, got " +
                   std::to_string(f.size())};
    TruthRow r;
    r.frame = f[0];
    if (r.frame.empty()) return Error{at + "empty frame name"};
    if (!parseDouble(f[1], &r.angle_deg))
      return Error{at + "angle_deg is not a number: '" + shown(f[1]) + "'"};
    if (occ_col >= 0) {
      const std::string& o = f[occ_col];
      if (o == "1" || o == "true")
        r.occluded = true;
      else if (o == "0" || o == "false")
        r.occluded = false;
      else
        return Error{at + "occluded must be 0 or 1, got '" + shown(o) + "'"};
    }
    rows.push_back(r);
  }
  return rows;
}

}  // namespace gonio::io
