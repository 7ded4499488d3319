#include "gonio/camera/camera_spec.h"

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <functional>
#include <optional>
#include <set>
#include <type_traits>
#include <utility>

#include "gonio/camera/factory.h"

namespace gonio::camera {

namespace {

// --- values ----------------------------------------------------------------

bool parseValue(const std::string& v, std::string* out) {
  *out = v;
  return true;
}

bool parseValue(const std::string& v, double* out) {
  if (v.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const double d = std::strtod(v.c_str(), &end);
  if (*end != '\0' || errno == ERANGE) return false;
  *out = d;
  return true;
}

bool parseValue(const std::string& v, long long* out) {
  if (v.empty()) return false;
  char* end = nullptr;
  errno = 0;
  const long long n = std::strtoll(v.c_str(), &end, 10);
  if (*end != '\0' || errno == ERANGE) return false;
  *out = n;
  return true;
}

// Any integer field (int, unsigned, std::uint32_t, ...), range-checked.
template <typename T>
requires(std::is_integral_v<T> && !std::is_same_v<T, bool> &&
         !std::is_same_v<T, long long>) bool parseValue(const std::string& v, T* out) {
  long long n = 0;
  if (!parseValue(v, &n) || !std::in_range<T>(n)) return false;
  *out = static_cast<T>(n);
  return true;
}

bool parseValue(const std::string& v, bool* out) {
  if (v == "true" || v == "1" || v == "yes" || v == "on") {
    *out = true;
  } else if (v == "false" || v == "0" || v == "no" || v == "off") {
    *out = false;
  } else {
    return false;
  }
  return true;
}

bool parseValue(const std::string& v, std::optional<double>* out) {
  double d = 0;
  if (!parseValue(v, &d)) return false;
  *out = d;
  return true;
}

bool parseValue(const std::string& v, std::optional<std::uint64_t>* out) {
  long long n = 0;
  if (!parseValue(v, &n) || n < 0) return false;
  *out = static_cast<std::uint64_t>(n);
  return true;
}

// [a,b,c] (the brackets may be left out for one number).
bool parseValue(const std::string& v, std::vector<double>* out) {
  std::string body = v;
  if (body.size() >= 2 && body.front() == '[' && body.back() == ']')
    body = body.substr(1, body.size() - 2);
  std::vector<double> list;
  size_t at = 0;
  while (at <= body.size() && !body.empty()) {
    const size_t comma = std::min(body.find(',', at), body.size());
    double d = 0;
    if (!parseValue(body.substr(at, comma - at), &d)) return false;
    list.push_back(d);
    at = comma + 1;
  }
  *out = std::move(list);
  return true;
}

const char* typeName(const std::string*) { return "a string"; }
const char* typeName(const double*) { return "a number"; }
template <typename T>
requires std::is_integral_v<T>
const char* typeName(const T*) {
  return std::is_signed_v<T> ? "an integer" : "a non-negative integer";
}
const char* typeName(const bool*) { return "true or false"; }
const char* typeName(const std::optional<double>*) { return "a number"; }
const char* typeName(const std::optional<std::uint64_t>*) { return "a non-negative integer"; }
const char* typeName(const std::vector<double>*) { return "a list of numbers ([a,b,c])"; }

// --- the table ---------------------------------------------------------------

// One key: its goniod.yaml path under `camera` and the field it sets. A field
// of a new type needs a parseValue and a typeName overload above.
struct KeyRow {
  std::string path;
  const char* type;
  std::function<bool(CameraSpec&, const std::string&)> set;
};

template <typename Access>
KeyRow row(const char* path, Access access) {
  using T = std::remove_pointer_t<decltype(access(std::declval<CameraSpec&>()))>;
  return {path, typeName(static_cast<const T*>(nullptr)),
          [access](CameraSpec& s, const std::string& v) { return parseValue(v, access(s)); }};
}

#define GONIO_KEY(path, field) row(path, [](CameraSpec& s) { return &s.field; })

const std::vector<KeyRow>& keyTable() {
  static const std::vector<KeyRow> rows = {
      // common to every backend (camera.*)
      GONIO_KEY("id", config.id),
      GONIO_KEY("path", config.path),
      GONIO_KEY("fps", config.fps),
      GONIO_KEY("as_fast_as_possible", config.as_fast_as_possible),
      GONIO_KEY("loop", config.loop),
      GONIO_KEY("buffer_frames", config.buffer_frames),
      GONIO_KEY("skip_unreadable_files", config.skip_unreadable_files),
      GONIO_KEY("faults.stall_at_s", config.faults.stall_at_s),
      GONIO_KEY("faults.stall_for_s", config.faults.stall_for_s),
      GONIO_KEY("faults.end_after_frames", config.faults.end_after_frames),
      GONIO_KEY("faults.error_after_frames", config.faults.error_after_frames),
      // camera.synthetic.*
      GONIO_KEY("synthetic.scene", scene),
      GONIO_KEY("synthetic.mode", config.synthetic.mode),
      GONIO_KEY("synthetic.time_origin", config.synthetic.time_origin),
      GONIO_KEY("synthetic.grid_step_deg", config.synthetic.grid_step_deg),
      GONIO_KEY("synthetic.cache_frames", config.synthetic.cache_frames),
      GONIO_KEY("synthetic.ring_frames", config.synthetic.ring_frames),
      GONIO_KEY("synthetic.render.blur_px", config.synthetic.render.blur_sigma_px),
      GONIO_KEY("synthetic.render.noise_grey", config.synthetic.render.noise_sigma_grey),
      GONIO_KEY("synthetic.render.exposure", config.synthetic.render.exposure),
      GONIO_KEY("synthetic.render.supersample", config.synthetic.render.supersample),
      GONIO_KEY("synthetic.trajectory.kind", config.synthetic.trajectory.kind),
      GONIO_KEY("synthetic.trajectory.amplitude_deg", config.synthetic.trajectory.amplitude_deg),
      GONIO_KEY("synthetic.trajectory.frequency_hz", config.synthetic.trajectory.frequency_hz),
      GONIO_KEY("synthetic.trajectory.offset_deg", config.synthetic.trajectory.offset_deg),
      GONIO_KEY("synthetic.trajectory.step_angles_deg",
                config.synthetic.trajectory.step_angles_deg),
      GONIO_KEY("synthetic.trajectory.hold_s", config.synthetic.trajectory.hold_s),
      GONIO_KEY("synthetic.trajectory.from_deg", config.synthetic.trajectory.from_deg),
      GONIO_KEY("synthetic.trajectory.to_deg", config.synthetic.trajectory.to_deg),
      GONIO_KEY("synthetic.trajectory.rate_deg_s", config.synthetic.trajectory.rate_deg_s),
      // camera.aravis.*
      GONIO_KEY("aravis.device", config.aravis.device),
      GONIO_KEY("aravis.pixel_format", config.aravis.pixel_format),
      GONIO_KEY("aravis.offset_x", config.aravis.offset_x),
      GONIO_KEY("aravis.offset_y", config.aravis.offset_y),
      GONIO_KEY("aravis.width", config.aravis.width),
      GONIO_KEY("aravis.height", config.aravis.height),
      GONIO_KEY("aravis.exposure_us", config.aravis.exposure_us),
      GONIO_KEY("aravis.gain", config.aravis.gain),
      GONIO_KEY("aravis.frame_rate", config.aravis.frame_rate),
      GONIO_KEY("aravis.trigger", config.aravis.trigger),
      GONIO_KEY("aravis.packet_size", config.aravis.packet_size),
      GONIO_KEY("aravis.socket_buffer_bytes", config.aravis.socket_buffer_bytes),
      GONIO_KEY("aravis.packet_resend", config.aravis.packet_resend),
      GONIO_KEY("aravis.packet_socket", config.aravis.packet_socket),
      GONIO_KEY("aravis.stream_priority", config.aravis.stream_priority),
      GONIO_KEY("aravis.buffers", config.aravis.buffers),
      GONIO_KEY("aravis.lost_after_ms", config.aravis.lost_after_ms),
      GONIO_KEY("aravis.reopen_every_ms", config.aravis.reopen_every_ms),
      // camera.v4l2.* (the backend's options join here, one row each)
      GONIO_KEY("v4l2.device", config.v4l2.device),
      GONIO_KEY("v4l2.pixel_format", config.v4l2.pixel_format),
      GONIO_KEY("v4l2.width", config.v4l2.width),
      GONIO_KEY("v4l2.height", config.v4l2.height),
      GONIO_KEY("v4l2.frame_rate", config.v4l2.frame_rate),
      GONIO_KEY("v4l2.exposure_us", config.v4l2.exposure_us),
      GONIO_KEY("v4l2.gain", config.v4l2.gain),
      GONIO_KEY("v4l2.buffers", config.v4l2.buffers),
      GONIO_KEY("v4l2.lost_after_ms", config.v4l2.lost_after_ms),
      GONIO_KEY("v4l2.reopen_every_ms", config.v4l2.reopen_every_ms),
      // camera.libcamera.*
      GONIO_KEY("libcamera.device", config.libcamera.device),
      GONIO_KEY("libcamera.role", config.libcamera.role),
      GONIO_KEY("libcamera.pixel_format", config.libcamera.pixel_format),
      GONIO_KEY("libcamera.width", config.libcamera.width),
      GONIO_KEY("libcamera.height", config.libcamera.height),
      GONIO_KEY("libcamera.exposure_us", config.libcamera.exposure_us),
      GONIO_KEY("libcamera.gain", config.libcamera.gain),
      GONIO_KEY("libcamera.frame_rate", config.libcamera.frame_rate),
      GONIO_KEY("libcamera.buffers", config.libcamera.buffers),
      GONIO_KEY("libcamera.lost_after_ms", config.libcamera.lost_after_ms),
      GONIO_KEY("libcamera.reopen_every_ms", config.libcamera.reopen_every_ms),
  };
  return rows;
}

#undef GONIO_KEY

bool isBackend(const std::string& name) {
  const auto& b = cameraBackends();
  return std::find(b.begin(), b.end(), name) != b.end();
}

// A common key: one that lies in no backend's section.
bool isCommon(const KeyRow& r) {
  const size_t dot = r.path.find('.');
  return dot == std::string::npos || !isBackend(r.path.substr(0, dot));
}

// The row a spec key of `backend` names: backend.key, else a common key.
const KeyRow* findKey(const std::string& backend, const std::string& key) {
  for (const KeyRow& r : keyTable())
    if (r.path == backend + "." + key) return &r;
  for (const KeyRow& r : keyTable())
    if (r.path == key && isCommon(r)) return &r;
  return nullptr;
}

// key=value items split at commas outside brackets.
std::vector<std::string> splitItems(const std::string& s) {
  std::vector<std::string> items;
  std::string cur;
  int depth = 0;
  for (char c : s) {
    if (c == '[') ++depth;
    if (c == ']' && depth > 0) --depth;
    if (c == ',' && depth == 0) {
      items.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  items.push_back(cur);
  return items;
}

std::string joinKeys(const std::vector<CameraSpecKey>& keys) {
  std::string s;
  for (const auto& k : keys) s += (s.empty() ? "" : ", ") + k.key;
  return s;
}

bool fail(std::string* why, const std::string& what) {
  if (why) *why = what;
  return false;
}

bool setItem(const std::string& backend, const std::string& item, std::set<std::string>* seen,
             CameraSpec* spec, std::string* why) {
  const size_t eq = item.find('=');
  if (eq == std::string::npos || eq == 0)
    return fail(why, backend + ": '" + item + "' is not key=value");
  const std::string key = item.substr(0, eq), value = item.substr(eq + 1);
  const KeyRow* r = findKey(backend, key);
  if (r == nullptr)
    return fail(why, backend + ": unknown key '" + key +
                         "' (keys: " + joinKeys(cameraSpecKeys(backend)) + ")");
  if (!seen->insert(r->path).second) return fail(why, backend + ": key '" + key + "' given twice");
  if (!r->set(*spec, value))
    return fail(why, backend + ": " + key + " must be " + r->type + " (got '" + value + "')");
  return true;
}

}  // namespace

std::vector<CameraSpecKey> cameraSpecKeys(const std::string& backend) {
  std::vector<CameraSpecKey> own, common;
  const std::string prefix = backend + ".";
  for (const KeyRow& r : keyTable()) {
    if (r.path.rfind(prefix, 0) == 0)
      own.push_back({r.path.substr(prefix.size()), r.path, r.type});
    else if (isCommon(r))
      common.push_back({r.path, r.path, r.type});
  }
  own.insert(own.end(), common.begin(), common.end());
  return own;
}

bool parseCameraSpec(const std::string& text, CameraSpec* spec, std::string* why) {
  *spec = CameraSpec{};
  const size_t colon = text.find(':');
  const std::string backend = text.substr(0, colon);
  if (!isBackend(backend)) {
    std::string names;
    for (const auto& b : cameraBackends()) names += (names.empty() ? "" : ", ") + b;
    return fail(why, "camera backend '" + backend + "' is not one of " + names +
                         " (a camera is BACKEND[:key=value,...])");
  }
  spec->config.backend = backend;
  if (colon == std::string::npos || colon + 1 == text.size()) return true;
  std::set<std::string> seen;
  for (const std::string& item : splitItems(text.substr(colon + 1)))
    if (!setItem(backend, item, &seen, spec, why)) return false;
  return true;
}

}  // namespace gonio::camera
