#include "gonio/daemon/state_store.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>
#include <vector>

#include "gonio/io/atomic_file.h"
#include "gonio/io/yaml_keys.h"

namespace gonio::daemon {
namespace {

namespace fs = std::filesystem;

std::string scalarText(const YAML::Node& n) {
  return n.IsScalar() ? "'" + n.Scalar() + "'" : std::string("a non-scalar");
}

// One key: absent keeps *out; present must convert and pass `ok`.
template <typename T, typename Ok>
std::string readKey(const YAML::Node& root, const char* key, const char* expect, Ok ok, T* out) {
  const YAML::Node n = root[key];
  if (!n || n.IsNull()) return {};
  T v{};
  try {
    v = n.as<T>();
  } catch (const YAML::Exception&) {
    return std::string(key) + ": must be " + expect + ", not " + scalarText(n);
  }
  if (!ok(v)) return std::string(key) + ": must be " + expect + ", not " + scalarText(n);
  *out = v;
  return {};
}

constexpr const char* kKeys[] = {"tare_deg", "direction", "enabled"};

// Every key known and given once.
std::string checkKeys(const YAML::Node& root) {
  if (auto k = io::repeatedKey(root)) return *k + ": given twice";
  for (const auto& kv : root) {
    const std::string k = kv.first.IsScalar() ? kv.first.Scalar() : std::string("?");
    if (std::find(std::begin(kKeys), std::end(kKeys), k) == std::end(kKeys))
      return "unknown key '" + k + "' (the keys are tare_deg, direction, enabled)";
  }
  return {};
}

}  // namespace

std::string formatAxisState(const AxisState& s) {
  std::ostringstream o;
  o.precision(12);
  o << "# goniod axis state: written by goniod, survives restarts\n"
    << "tare_deg: " << s.tare_deg << "\ndirection: " << s.direction
    << "\nenabled: " << (s.enabled ? "true" : "false") << "\n";
  return o.str();
}

io::Result<AxisState> parseAxisState(const std::string& text, const std::string& what,
                                     int default_direction) {
  AxisState s;
  s.direction = default_direction;
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    return io::Error{what + ": not valid YAML (line " + std::to_string(e.mark.line + 1) + ": " +
                     e.msg + ")"};
  }
  if (!root.IsMap()) return io::Error{what + ": not a mapping of tare_deg, direction, enabled"};
  std::string why = checkKeys(root);
  if (why.empty())
    why = readKey(
        root, "tare_deg", "a finite number of degrees within +-360",
        [](double v) { return std::isfinite(v) && std::fabs(v) <= kMaxTareDeg; }, &s.tare_deg);
  if (why.empty())
    why = readKey(
        root, "direction", "1 or -1", [](int v) { return v == 1 || v == -1; }, &s.direction);
  if (why.empty())
    why = readKey(
        root, "enabled", "true or false", [](bool) { return true; }, &s.enabled);
  if (!why.empty()) return io::Error{what + ": " + why};
  return s;
}

std::string StateStore::path(const std::string& axis) const {
  return (fs::path(dir_) / (axis + ".state.yaml")).string();
}

std::string StateStore::backupPath(const std::string& axis) const { return path(axis) + ".bak"; }

namespace {

// One file: missing gives the defaults; otherwise it must parse.
io::Result<AxisState> loadFile(const std::string& p, int default_direction) {
  std::error_code ec;
  if (!fs::exists(p, ec)) {
    AxisState s;
    s.direction = default_direction;
    return s;
  }
  auto text = io::readWholeFile(p);
  if (!text) return io::Error{text.error()};
  return parseAxisState(text.value(), p, default_direction);
}

}  // namespace

StartState StateStore::loadAtStart(const std::string& axis, int default_direction) const {
  StartState r;
  auto s = load(axis, default_direction);
  if (s) {
    r.state = s.value();
    return r;
  }
  r.note = s.error() + "; state file refused";
  std::error_code ec;
  if (fs::exists(backupPath(axis), ec)) {
    auto b = loadFile(backupPath(axis), default_direction);
    if (b) {
      r.state = b.value();
      r.note += ": using goniod's last copy " + backupPath(axis);
      return r;
    }
    r.note += "; its backup too: " + b.error();
  }
  r.state.direction = default_direction;
  r.trusted = false;
  r.note += "; no angle until a command or a reload (SIGHUP) sets a valid state";
  return r;
}

io::Result<AxisState> StateStore::load(const std::string& axis, int default_direction) const {
  return loadFile(path(axis), default_direction);
}

io::Status StateStore::save(const std::string& axis, const AxisState& s) const {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  const std::string text = formatAxisState(s);
  if (auto st = io::writeFileAtomically(path(axis), text); !st) return st;
  return io::writeFileAtomically(backupPath(axis), text);
}

}  // namespace gonio::daemon
