#include "gonio/daemon/config.h"

#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <set>
#include <sstream>

#include "gonio/base/units.h"
#include "gonio/io/calibration_file.h"
#include "gonio/io/yaml_keys.h"

namespace gonio::daemon {
namespace {

namespace fs = std::filesystem;
using base::kDeg;
using io::Error;

// A YAML mapping read key by key: every problem is recorded with its key path;
// keys nobody asked for are errors too (a typo must not pass silently).
class Section {
 public:
  Section(YAML::Node node, std::string path, std::vector<std::string>* errors)
      : node_(std::move(node)), path_(std::move(path)), errors_(errors) {
    if (node_ && !node_.IsMap() && !node_.IsNull()) fail("", "must be a mapping of keys");
  }
  ~Section() {
    if (!node_ || !node_.IsMap()) return;
    if (auto k = io::repeatedKey(node_)) fail(*k, "given twice");
    for (const auto& kv : node_) {
      const std::string k = kv.first.as<std::string>();
      if (!used_.count(k)) fail(k, "unknown key");
    }
  }
  bool has(const std::string& key) {
    used_.insert(key);
    return node_ && node_.IsMap() && node_[key] && !node_[key].IsNull();
  }
  template <typename T>
  void get(const std::string& key, T* out) {
    if (!has(key)) return;
    try {
      *out = node_[key].as<T>();
    } catch (const YAML::Exception&) {
      fail(key, std::string("must be ") + typeName(out));
    }
  }
  void get(const std::string& key, std::uint32_t* out) {
    if (!has(key)) return;
    try {
      const std::string s = node_[key].as<std::string>();
      size_t pos = 0;
      const unsigned long v = std::stoul(s, &pos, 0);  // accepts 0x120
      if (pos != s.size()) throw std::invalid_argument(s);
      *out = static_cast<std::uint32_t>(v);
    } catch (const std::exception&) {
      fail(key, "must be a non-negative integer (decimal or 0x hex)");
    }
  }
  void get(const std::string& key, std::optional<double>* out) {
    double v = 0;
    if (!has(key)) return;
    get(key, &v);
    *out = v;
  }
  void get(const std::string& key, std::optional<std::uint64_t>* out) {
    std::uint64_t v = 0;
    if (!has(key)) return;
    get(key, &v);
    *out = v;
  }
  Section child(const std::string& key) {
    used_.insert(key);
    return Section(node_ && node_.IsMap() ? node_[key] : YAML::Node(), join(key), errors_);
  }
  YAML::Node raw(const std::string& key) {
    used_.insert(key);
    return node_ && node_.IsMap() ? node_[key] : YAML::Node();
  }
  void fail(const std::string& key, const std::string& what) {
    errors_->push_back((key.empty() ? path_ : join(key)) + ": " + what);
  }
  const std::string& path() const { return path_; }
  std::string join(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

 private:
  static const char* typeName(const double*) { return "a number"; }
  static const char* typeName(const int*) { return "an integer"; }
  static const char* typeName(const std::uint64_t*) { return "a non-negative integer"; }
  static const char* typeName(const bool*) { return "true or false"; }
  static const char* typeName(const std::string*) { return "a string"; }
  static const char* typeName(const char*) { return "one character"; }
  static const char* typeName(const std::vector<double>*) { return "a list of numbers"; }

  YAML::Node node_;
  std::string path_;
  std::vector<std::string>* errors_;
  std::set<std::string> used_;
};

std::string resolve(const fs::path& base, const std::string& p) {
  if (p.empty()) return p;
  const fs::path q(p);
  return (q.is_absolute() ? q : base / q).lexically_normal().string();
}

void readSynthetic(Section y, const fs::path& dir, camera::SyntheticConfig* sc,
                   std::string* scene) {
  std::string sp;
  y.get("scene", &sp);
  *scene = resolve(dir, sp);
  y.get("mode", &sc->mode);
  y.get("time_origin", &sc->time_origin);
  y.get("grid_step_deg", &sc->grid_step_deg);
  y.get("cache_frames", &sc->cache_frames);
  y.get("ring_frames", &sc->ring_frames);
  {
    Section r = y.child("render");
    r.get("blur_px", &sc->render.blur_sigma_px);
    r.get("noise_grey", &sc->render.noise_sigma_grey);
    r.get("exposure", &sc->render.exposure);
    r.get("supersample", &sc->render.supersample);
  }
  Section t = y.child("trajectory");
  auto& tr = sc->trajectory;
  t.get("kind", &tr.kind);
  t.get("amplitude_deg", &tr.amplitude_deg);
  t.get("frequency_hz", &tr.frequency_hz);
  t.get("offset_deg", &tr.offset_deg);
  t.get("step_angles_deg", &tr.step_angles_deg);
  t.get("hold_s", &tr.hold_s);
  t.get("from_deg", &tr.from_deg);
  t.get("to_deg", &tr.to_deg);
  t.get("rate_deg_s", &tr.rate_deg_s);
}

void readAravis(Section a, camera::AravisConfig* ac) {
  a.get("device", &ac->device);
  a.get("pixel_format", &ac->pixel_format);
  a.get("offset_x", &ac->offset_x);
  a.get("offset_y", &ac->offset_y);
  a.get("width", &ac->width);
  a.get("height", &ac->height);
  a.get("exposure_us", &ac->exposure_us);
  a.get("gain", &ac->gain);
  a.get("frame_rate", &ac->frame_rate);
  a.get("trigger", &ac->trigger);
  a.get("packet_size", &ac->packet_size);
  a.get("socket_buffer_bytes", &ac->socket_buffer_bytes);
  a.get("packet_resend", &ac->packet_resend);
  a.get("packet_socket", &ac->packet_socket);
  a.get("stream_priority", &ac->stream_priority);
  a.get("buffers", &ac->buffers);
  a.get("lost_after_ms", &ac->lost_after_ms);
  a.get("reopen_every_ms", &ac->reopen_every_ms);
}

void readV4l2(Section v, camera::V4l2Config* vc) {
  v.get("device", &vc->device);
  v.get("pixel_format", &vc->pixel_format);
  v.get("width", &vc->width);
  v.get("height", &vc->height);
  v.get("frame_rate", &vc->frame_rate);
  v.get("exposure_us", &vc->exposure_us);
  v.get("gain", &vc->gain);
  v.get("buffers", &vc->buffers);
  v.get("lost_after_ms", &vc->lost_after_ms);
  v.get("reopen_every_ms", &vc->reopen_every_ms);
}

void readLibcamera(Section l, camera::LibcameraConfig* lc) {
  l.get("device", &lc->device);
  l.get("role", &lc->role);
  l.get("pixel_format", &lc->pixel_format);
  l.get("width", &lc->width);
  l.get("height", &lc->height);
  l.get("exposure_us", &lc->exposure_us);
  l.get("gain", &lc->gain);
  l.get("frame_rate", &lc->frame_rate);
  l.get("buffers", &lc->buffers);
  l.get("lost_after_ms", &lc->lost_after_ms);
  l.get("reopen_every_ms", &lc->reopen_every_ms);
}

void readCamera(Section s, const fs::path& dir, camera::CameraConfig* c, std::string* scene) {
  s.get("id", &c->id);
  s.get("backend", &c->backend);
  std::string path;
  s.get("path", &path);
  c->path = resolve(dir, path);
  s.get("fps", &c->fps);
  s.get("as_fast_as_possible", &c->as_fast_as_possible);
  s.get("loop", &c->loop);
  s.get("buffer_frames", &c->buffer_frames);
  s.get("skip_unreadable_files", &c->skip_unreadable_files);
  readSynthetic(s.child("synthetic"), dir, &c->synthetic, scene);
  readAravis(s.child("aravis"), &c->aravis);
  readV4l2(s.child("v4l2"), &c->v4l2);
  readLibcamera(s.child("libcamera"), &c->libcamera);
  {
    Section f = s.child("faults");
    f.get("stall_at_s", &c->faults.stall_at_s);
    f.get("stall_for_s", &c->faults.stall_for_s);
    f.get("end_after_frames", &c->faults.end_after_frames);
    f.get("error_after_frames", &c->faults.error_after_frames);
  }
}

// The synthetic camera renders the scene an axis calibration file describes
// (the truth); it is loaded now so that validation sees it.
void loadScene(const std::string& key, AxisConfig* a, std::vector<std::string>* errors) {
  if (a->camera.backend != "synthetic" || a->scene_path.empty()) return;
  auto f = io::readAxisCalibrationFile(a->scene_path);
  if (!f) {
    errors->push_back(key + ".camera.synthetic.scene: " + f.error());
    return;
  }
  a->camera.synthetic.camera = f->camera;
  a->camera.synthetic.target = f->target;
  a->camera.synthetic.axis = f->axis;
}

void readEstimator(Section e, vision::AngleEstimatorOptions* o) {
  e.get("min_points", &o->min_points);
  e.get("max_rms_px", &o->max_rms_px);
  e.get("max_sigma_deg", &o->max_sigma_deg);
  e.get("eligibility_ratio", &o->eligibility_ratio);
  e.get("tau_m_fraction", &o->tau_m_fraction);
  e.get("tau_alpha_deg", &o->tau_alpha_deg);
  e.get("mismatch_floor_px", &o->mismatch_floor_px);
  e.get("mismatch_p", &o->mismatch_p);
}

// The file speaks degrees; the filter radians.
void readRate(Section r, vision::RateFilterOptions* o) {
  // The constant-velocity filter's knob has no meaning for the bank that
  // replaced it (issue 12): refuse it rather than ignore a tuning.
  if (r.has("accel_noise_deg_s2")) {
    r.fail("accel_noise_deg_s2",
           "no longer used (the rate filter is now judged by its total error); set "
           "rate_bandwidth_hz instead (default 24: the rate follows motion up to about 24 Hz "
           "without lag; lower it for less rate noise, see config/goniod.yaml)");
  }
  r.get("rate_bandwidth_hz", &o->bandwidth_hz);
  r.get("min_updates", &o->min_updates);
  double max_sigma_deg = o->max_rate_sigma_rad_s / kDeg;
  r.get("max_rate_sigma_deg_s", &max_sigma_deg);
  o->max_rate_sigma_rad_s = max_sigma_deg * kDeg;
}

void readDetector(Section d, vision::TrackerOptions* o) {
  d.get("min_spacing_px", &o->detector.min_spacing_px);
  d.get("min_contrast", &o->detector.min_contrast);
  d.get("search_fraction", &o->search_fraction);
}

AxisConfig readAxis(Section s, const fs::path& dir, std::vector<std::string>* errors) {
  AxisConfig a;
  s.get("name", &a.name);
  std::string cal;
  s.get("calibration", &cal);
  a.calibration_path = resolve(dir, cal);
  s.get("direction", &a.direction);
  s.get("tracking", &a.tracking);
  s.get("mismatch_alarm_frames", &a.mismatch_alarm_frames);
  readCamera(s.child("camera"), dir, &a.camera, &a.scene_path);
  loadScene(s.path(), &a, errors);
  readEstimator(s.child("estimator"), &a.estimator);
  readRate(s.child("rate"), &a.rate);
  readDetector(s.child("detector"), &a.tracker);
  return a;
}

void readAxes(Section& top, const fs::path& dir, std::vector<AxisConfig>* axes,
              std::vector<std::string>* errors) {
  const YAML::Node list = top.raw("axes");
  if (!list || !list.IsSequence()) return;  // validate() says what is missing
  for (size_t i = 0; i < list.size(); ++i)
    axes->push_back(
        readAxis(Section(list[i], "axes[" + std::to_string(i) + "]", errors), dir, errors));
}

void readCan(Section c, CanOutputConfig* can) {
  c.get("enabled", &can->enabled);
  c.get("transport", &can->transport);
  c.get("log_path", &can->log_path);
  c.get("interface", &can->interface);
  c.get("base_id", &can->encoder.base_id);
  c.get("extended_ids", &can->encoder.extended_ids);
  c.get("axis_stride", &can->encoder.axis_stride);
  c.get("publish_period_ms", &can->encoder.publish_period_ms);
  c.get("send_rate_frame", &can->encoder.send_rate_frame);
  c.get("send_time_frame", &can->encoder.send_time_frame);
  c.get("commands_enabled", &can->encoder.commands_enabled);
}

void readModbus(Section m, ModbusOutputConfig* mb) {
  m.get("enabled", &mb->enabled);
  m.get("transport", &mb->server.transport);
  m.get("address", &mb->server.tcp_address);
  m.get("port", &mb->server.tcp_port);
  m.get("max_clients", &mb->server.max_clients);
  m.get("idle_timeout_ms", &mb->server.idle_timeout_ms);
  m.get("request_timeout_ms", &mb->server.request_timeout_ms);
  m.get("rtu_device", &mb->server.rtu_device);
  m.get("rtu_baud", &mb->server.rtu_baud);
  m.get("rtu_parity", &mb->server.rtu_parity);
  m.get("rtu_data_bits", &mb->server.rtu_data_bits);
  m.get("rtu_stop_bits", &mb->server.rtu_stop_bits);
  m.get("unit_id", &mb->server.unit_id);
  m.get("word_order", &mb->server.word_order);
}

// What the buses take from the rest of the file.
void deriveOutputs(DaemonConfig* cfg) {
  const int axes = std::max<int>(1, static_cast<int>(cfg->axes.size()));
  cfg->can.encoder.axis_count = axes;
  cfg->modbus.server.num_axes = axes;
  cfg->modbus.server.stale_timeout_ms = cfg->stale_timeout_ms;
}

io::Result<YAML::Node> readYaml(const std::string& path) {
  try {
    return YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    return Error{path + ": cannot be read (missing or not readable)"};
  } catch (const YAML::Exception& e) {
    return Error{path + ": not valid YAML (line " + std::to_string(e.mark.line + 1) + ": " + e.msg +
                 ")"};
  }
}

// The first problem in full, and how many more there are.
std::string summarize(const std::string& path, const std::vector<std::string>& errors) {
  std::ostringstream msg;
  msg << path << ": " << errors.front();
  if (errors.size() > 1)
    msg << " (and " << errors.size() - 1 << " more problem" << (errors.size() > 2 ? "s" : "")
        << ": " << errors[1] << (errors.size() > 2 ? "; ..." : "") << ")";
  return msg.str();
}

}  // namespace

io::Result<DaemonConfig> loadConfig(const std::string& path) {
  DaemonConfig cfg;
  std::error_code ec;
  const fs::path abs = fs::absolute(path, ec);
  cfg.path = abs.string();
  const fs::path dir = abs.parent_path();
  auto root = readYaml(path);
  if (!root) return Error{root.error()};
  std::vector<std::string> errors;  // types, unknown keys, unreadable scenes
  {
    Section top(root.value(), "", &errors);
    std::string state_dir = cfg.state_dir;
    top.get("state_dir", &state_dir);
    cfg.state_dir = resolve(dir, state_dir);
    top.get("stale_timeout_ms", &cfg.stale_timeout_ms);
    top.get("session_log", &cfg.session_log);
    readAxes(top, dir, &cfg.axes, &errors);
    Section out = top.child("outputs");
    readCan(out.child("can"), &cfg.can);
    readModbus(out.child("modbus"), &cfg.modbus);
  }
  deriveOutputs(&cfg);
  for (std::string& p : cfg.problems()) errors.push_back(std::move(p));
  if (!errors.empty()) return Error{summarize(path, errors)};
  return cfg;
}

}  // namespace gonio::daemon
