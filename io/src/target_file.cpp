#include "gonio/io/target_file.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>
#include <sstream>

#include "gonio/io/atomic_file.h"
#include "gonio/io/yaml_keys.h"

namespace gonio::io {

const char* targetTypeName(vision::Target::Type type) {
  switch (type) {
    case vision::Target::Type::kCheckerboard:
      return "checkerboard";
  }
  return "unknown";
}

namespace {

// One line: yaml-cpp messages carry "yaml-cpp: error at line 3, column 5: ...".
std::string oneLine(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

Result<int> intKey(const YAML::Node& root, const std::string& key, const std::string& name) {
  const YAML::Node n = root[key];
  if (!n) return Error{name + ": missing key '" + key + "'"};
  if (!n.IsScalar()) return Error{name + ": key '" + key + "' must be an integer"};
  try {
    const std::string s = n.Scalar();
    size_t pos = 0;
    const long v = std::stol(s, &pos);
    if (pos != s.size()) throw std::invalid_argument(s);
    return static_cast<int>(v);
  } catch (const std::exception&) {
    return Error{name + ": key '" + key + "' must be an integer, got '" + n.Scalar() + "'"};
  }
}

Result<double> numberKey(const YAML::Node& root, const std::string& key, const std::string& name) {
  const YAML::Node n = root[key];
  if (!n) return Error{name + ": missing key '" + key + "'"};
  if (!n.IsScalar()) return Error{name + ": key '" + key + "' must be a number"};
  const std::string s = n.Scalar();
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !std::isfinite(v))
    return Error{name + ": key '" + key + "' must be a finite number, got '" + s + "'"};
  return v;
}

}  // namespace

Result<vision::Target> parseTargetYaml(const std::string& text, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    return Error{name + ": not valid YAML: " + oneLine(e.what())};
  }
  if (!root || root.IsNull()) return Error{name + ": empty target file"};
  if (!root.IsMap()) return Error{name + ": expected a map with keys type, cols, rows, square_mm"};
  if (auto k = repeatedKey(root)) return Error{name + ": key '" + *k + "' given twice"};
  static const std::set<std::string> known = {"type", "cols", "rows", "square_mm"};
  for (const auto& kv : root) {
    const std::string key = kv.first.as<std::string>("");
    if (!known.count(key))
      return Error{name + ": unknown key '" + key + "' (expected type, cols, rows, square_mm)"};
  }
  const YAML::Node type = root["type"];
  if (!type) return Error{name + ": missing key 'type' (e.g. type: checkerboard)"};
  if (!type.IsScalar() || type.Scalar() != "checkerboard")
    return Error{name + ": key 'type': unknown target type '" +
                 (type.IsScalar() ? type.Scalar() : std::string("?")) +
                 "' (supported: checkerboard)"};
  vision::Target t;
  t.type = vision::Target::Type::kCheckerboard;
  auto cols = intKey(root, "cols", name);
  if (!cols) return Error{cols.error()};
  auto rows = intKey(root, "rows", name);
  if (!rows) return Error{rows.error()};
  auto sq = numberKey(root, "square_mm", name);
  if (!sq) return Error{sq.error()};
  t.cols = cols.value();
  t.rows = rows.value();
  t.square_mm = sq.value();
  const std::string why = t.validate();
  if (!why.empty()) return Error{name + ": " + why};
  return t;
}

Result<vision::Target> readTargetFile(const std::string& path) {
  auto text = readWholeFile(path);
  if (!text) return Error{text.error()};
  return parseTargetYaml(text.value(), path);
}

std::string targetYaml(const vision::Target& target) {
  std::ostringstream s;
  s.precision(17);
  s << "# gonio target: inner corners cols x rows, grid pitch square_mm\n"
    << "type: " << targetTypeName(target.type) << "\n"
    << "cols: " << target.cols << "\n"
    << "rows: " << target.rows << "\n"
    << "square_mm: " << target.square_mm << "\n";
  return s.str();
}

Status writeTargetFile(const std::string& path, const vision::Target& target) {
  return writeFileAtomically(path, targetYaml(target));
}

}  // namespace gonio::io
