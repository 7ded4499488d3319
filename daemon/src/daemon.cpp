#include "gonio/daemon/daemon.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/eventfd.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <systemd/sd-daemon.h>
#include <time.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <vector>

#include "gonio/bus/can/socketcan.h"
#include "gonio/camera/factory.h"
#include "gonio/daemon/axis_runner.h"
#include "gonio/daemon/clock.h"
#include "gonio/io/atomic_file.h"
#include "gonio/io/calibration_file.h"

namespace gonio::daemon {
namespace {

namespace fs = std::filesystem;

void logLine(const std::string& s) {
  std::fprintf(stderr, "goniod: %s\n", s.c_str());
  std::fflush(stderr);
}

// Loads and checks an axis calibration for `axis`; the message names the file.
io::Result<std::shared_ptr<const vision::AxisCalibration>> loadCalibration(const AxisConfig& axis) {
  auto f = io::readAxisCalibrationFile(axis.calibration_path);
  if (!f) return io::Error{f.error()};
  auto c = std::make_shared<vision::AxisCalibration>(f->axisCalibration());
  if (axis.camera.backend == "synthetic") {
    const auto& sc = axis.camera.synthetic;
    if (sc.camera.width != c->camera.width || sc.camera.height != c->camera.height)
      return io::Error{axis.calibration_path + ": calibration is for " +
                       std::to_string(c->camera.width) + "x" + std::to_string(c->camera.height) +
                       " images, the camera gives " + std::to_string(sc.camera.width) + "x" +
                       std::to_string(sc.camera.height)};
    const vision::Target& t = sc.target;
    if (t.cols != c->target.cols || t.rows != c->target.rows || t.square_mm != c->target.square_mm)
      return io::Error{axis.calibration_path + ": calibration is for a " +
                       std::to_string(c->target.cols) + " x " + std::to_string(c->target.rows) +
                       " target, the scene shows " + std::to_string(t.cols) + " x " +
                       std::to_string(t.rows)};
  }
  return std::shared_ptr<const vision::AxisCalibration>(std::move(c));
}

struct AxisSettingsState {
  double tare_deg = 0;
  int direction = 1;
  bool enabled = true;
};

std::string statePath(const DaemonConfig& cfg, const AxisConfig& a) {
  return (fs::path(cfg.state_dir) / (a.name + ".state.yaml")).string();
}

AxisSettingsState loadState(const DaemonConfig& cfg, const AxisConfig& a) {
  AxisSettingsState s;
  s.direction = a.direction;
  const std::string p = statePath(cfg, a);
  if (!fs::exists(p)) return s;
  try {
    const YAML::Node n = YAML::LoadFile(p);
    s.tare_deg = n["tare_deg"].as<double>(0.0);
    s.direction = n["direction"].as<int>(a.direction) >= 0 ? 1 : -1;
    s.enabled = n["enabled"].as<bool>(true);
  } catch (const YAML::Exception& e) {
    logLine(p + ": unreadable state (" + e.msg + "); using tare 0, direction " +
            std::to_string(a.direction));
  }
  return s;
}

void saveState(const DaemonConfig& cfg, const AxisConfig& a, const AxisSettingsState& s) {
  std::error_code ec;
  fs::create_directories(cfg.state_dir, ec);
  std::ostringstream o;
  o.precision(12);
  o << "# goniod axis state: written by goniod, survives restarts\n"
    << "tare_deg: " << s.tare_deg << "\ndirection: " << s.direction
    << "\nenabled: " << (s.enabled ? "true" : "false") << "\n";
  if (auto st = io::writeFileAtomically(statePath(cfg, a), o.str()); !st) logLine(st.error());
}

class Daemon {
 public:
  explicit Daemon(const DaemonConfig& cfg) : cfg_(cfg) {}
  int run();

 private:
  bool setup();
  void onMeasurement(const bus::Measurement& m);  // measure threads
  void drain();                                   // event loop
  void publish(const bus::Measurement& m);
  void tick();
  void reload();
  void applyTare(int axis, std::optional<double> reference_deg, std::optional<double> offset_deg,
                 std::optional<int> direction, std::optional<bool> enabled);
  void handleCanCommands();
  void handleModbusCommands();
  std::string statusText() const;

  const DaemonConfig& cfg_;
  std::vector<std::unique_ptr<AxisRunner>> axes_;
  std::vector<AxisSettingsState> settings_;
  std::unique_ptr<bus::can::CanEncoder> encoder_;
  std::unique_ptr<bus::can::CanTransport> can_;
  std::unique_ptr<bus::modbus::ModbusServer> modbus_;
  std::FILE* session_ = nullptr;

  int event_fd_ = -1, timer_fd_ = -1, signal_fd_ = -1;
  std::mutex mu_;                         // guards pending_
  std::deque<bus::Measurement> pending_;  // measure threads -> loop
  static constexpr size_t kPendingMax = 1024;
  std::uint64_t pending_dropped_ = 0;

  struct AxisLive {
    bus::Measurement last;             // last published
    std::int64_t last_fresh_mono = 0;  // capture time of the last valid measurement
    std::int64_t last_any_mono = 0;    // result time of the last measurement of any status
    std::int64_t last_stale_pub = 0;
    std::int64_t last_periodic_pub = 0;
    bool stale = false;
    bool mismatch_alarm = false;  // CalibrationMismatch bit of the last measurement
  };
  std::vector<AxisLive> live_;
  std::vector<std::uint64_t> last_heartbeat_;
  bool ready_sent_ = false;
  std::int64_t watchdog_usec_ = 0, last_watchdog_ = 0, last_status_ = 0;
};

bool Daemon::setup() {
  event_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  timer_fd_ = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  sigset_t mask;
  sigemptyset(&mask);
  sigaddset(&mask, SIGHUP);
  sigaddset(&mask, SIGTERM);
  sigaddset(&mask, SIGINT);
  pthread_sigmask(SIG_BLOCK, &mask, nullptr);  // before any thread starts: all inherit it
  signal(SIGPIPE, SIG_IGN);
  signal_fd_ = signalfd(-1, &mask, SFD_NONBLOCK | SFD_CLOEXEC);
  if (event_fd_ < 0 || timer_fd_ < 0 || signal_fd_ < 0) {
    logLine(std::string("cannot create event descriptors: ") + std::strerror(errno));
    return false;
  }
  itimerspec its{};
  its.it_interval.tv_nsec = 10'000'000;  // 10 ms: staleness within 100 ms needs a fine tick
  its.it_value.tv_nsec = 10'000'000;
  timerfd_settime(timer_fd_, 0, &its, nullptr);

  if (cfg_.can.enabled) {
    encoder_ = std::make_unique<bus::can::CanEncoder>(cfg_.can.encoder);
    std::string why;
    if (cfg_.can.transport == "log") {
      bus::can::CandumpLogConfig lc;
      lc.path = cfg_.can.log_path;
      lc.interface = cfg_.can.interface;
      can_ = bus::can::CandumpLogWriter::open(lc, &why);
    } else {
      bus::can::SocketCanConfig sc;
      sc.interface = cfg_.can.interface;
      if (cfg_.can.encoder.commands_enabled) sc.rx_ids = encoder_->commandIds();
      sc.rx_extended = cfg_.can.encoder.extended_ids;
      can_ = bus::can::SocketCanTransport::open(sc, &why);
    }
    if (!can_) {
      logLine("CAN: " + why);
      return false;
    }
  }
  if (cfg_.modbus.enabled) {
    modbus_ = std::make_unique<bus::modbus::ModbusServer>(cfg_.modbus.server);
    if (!modbus_->start()) {
      logLine("Modbus: " + modbus_->error());
      return false;
    }
  }
  if (!cfg_.session_log.empty()) {
    const bool fresh = !fs::exists(cfg_.session_log);
    session_ = std::fopen(cfg_.session_log.c_str(), "a");
    if (!session_) {
      logLine(cfg_.session_log + ": cannot open the session log: " + std::strerror(errno));
      return false;
    }
    if (fresh)
      std::fprintf(session_,
                   "axis,counter,sequence,t_capture_wall_ns,t_capture_mono_ns,t_arrival_mono_ns,t_"
                   "result_mono_ns,t_published_mono_ns,valid,angle_deg,rate_deg_s,sigma_deg,points,"
                   "status,truth_angle_deg,rate_valid\n");
  }

  for (size_t i = 0; i < cfg_.axes.size(); ++i) {
    const AxisConfig& a = cfg_.axes[i];
    std::string why;
    auto cam = camera::makeCamera(a.camera, &why);
    if (!cam) {
      logLine("axis " + a.name + ": camera: " + why);
      return false;
    }
    auto runner =
        std::make_unique<AxisRunner>(static_cast<int>(i), a, std::move(cam),
                                     [this](const bus::Measurement& m) { onMeasurement(m); });
    auto calib = loadCalibration(a);
    if (calib)
      runner->setCalibration(calib.value());
    else
      logLine("axis " + a.name + ": " + calib.error() +
              "; no angle until a valid calibration is loaded (SIGHUP)");
    settings_.push_back(loadState(cfg_, a));
    runner->setTare(settings_.back().tare_deg, settings_.back().direction);
    runner->setEnabled(settings_.back().enabled);
    if (modbus_)
      modbus_->setAxisSettings(
          static_cast<int>(i),
          {settings_.back().tare_deg, settings_.back().direction, settings_.back().enabled});
    axes_.push_back(std::move(runner));
  }
  live_.resize(axes_.size());
  last_heartbeat_.assign(axes_.size(), 0);
  const std::int64_t now = monoNs();
  for (auto& l : live_) l.last_fresh_mono = now, l.last_any_mono = now;
  for (auto& r : axes_) {
    std::string why;
    if (!r->start(&why))
      logLine("axis " + r->config().name + ": camera: " + why + " (camera fault)");
  }
  std::uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) > 0) watchdog_usec_ = static_cast<std::int64_t>(usec);
  return true;
}

void Daemon::onMeasurement(const bus::Measurement& m) {
  {
    std::lock_guard lock(mu_);
    if (pending_.size() >= kPendingMax) {
      pending_.pop_front();
      ++pending_dropped_;
    }
    pending_.push_back(m);
  }
  const std::uint64_t one = 1;
  (void)!write(event_fd_, &one, sizeof one);
}

void Daemon::publish(const bus::Measurement& m) {
  AxisLive& l = live_[m.axis];
  l.last = m;
  const bool periodic = cfg_.can.enabled && cfg_.can.encoder.publish_period_ms > 0;
  if (can_ && encoder_ && !periodic)
    for (const auto& fr : encoder_->encode(m)) can_->write(fr);
  if (modbus_) modbus_->update(m);
  if (session_) {
    // t_published: after the CAN write and the Modbus update (latency benchmarks).
    std::fprintf(
        session_, "%d,%u,%llu,%lld,%lld,%lld,%lld,%lld,%d,%.6f,%.6f,%.6f,%u,%u,%.6f,%d\n", m.axis,
        m.counter, static_cast<unsigned long long>(m.sequence),
        static_cast<long long>(m.t_capture_wall_ns), static_cast<long long>(m.t_capture_mono_ns),
        static_cast<long long>(m.t_arrival_mono_ns), static_cast<long long>(m.t_result_mono_ns),
        static_cast<long long>(monoNs()), m.valid ? 1 : 0, m.angle_deg, m.rate_deg_s, m.sigma_deg,
        m.points, m.status, m.truth_angle_deg, m.rate_valid ? 1 : 0);
  }
}

void Daemon::drain() {
  std::uint64_t n;
  (void)!read(event_fd_, &n, sizeof n);
  std::deque<bus::Measurement> batch;
  {
    std::lock_guard lock(mu_);
    batch.swap(pending_);
  }
  for (bus::Measurement& m : batch) {
    AxisLive& l = live_[m.axis];
    l.last_any_mono = m.t_result_mono_ns;
    if (m.valid) {
      l.last_fresh_mono = m.t_capture_mono_ns;
      if (l.stale) logLine("axis " + axes_[m.axis]->config().name + ": measuring again");
      l.stale = false;
    }
    const bool alarm = (m.status & bus::kStatusCalibrationMismatch) != 0;
    if (alarm != l.mismatch_alarm)
      logLine(
          "axis " + axes_[m.axis]->config().name +
          (alarm ? ": ALARM: the calibration no longer fits the images (camera moved, zoomed or "
                   "rolled since calibration?); no angle until it fits again or a new calibration "
                   "is loaded"
                 : ": the calibration fits the images again; alarm cleared"));
    l.mismatch_alarm = alarm;
    // A camera fault rides on every message of that axis until it clears.
    const CameraState cs = axes_[m.axis]->cameraState();
    if (cs == CameraState::kFailed || cs == CameraState::kEnded)
      m.status |= bus::kStatusCameraFault;
    publish(m);
  }
  if (!ready_sent_) {
    for (const auto& a : axes_)
      if (a->cameraState() == CameraState::kStreaming) {
        sd_notify(0, "READY=1");
        ready_sent_ = true;
        logLine("ready: " + statusText());
        break;
      }
  }
}

void Daemon::tick() {
  std::uint64_t n;
  (void)!read(timer_fd_, &n, sizeof n);
  const std::int64_t now = monoNs();
  const std::int64_t stale_ns = std::int64_t{cfg_.stale_timeout_ms} * 1'000'000;
  for (size_t i = 0; i < axes_.size(); ++i) {
    AxisLive& l = live_[i];
    // Stale: no fresh (valid) measurement within the timeout. Say so at once
    // and then every 50 ms, so no bus keeps showing an old angle as ok.
    if (now - l.last_fresh_mono > stale_ns) {
      if (!l.stale || now - l.last_stale_pub > 50'000'000) {
        if (!l.stale)
          logLine("axis " + axes_[i]->config().name + ": stale (" +
                  cameraStateName(axes_[i]->cameraState()) + ")");
        l.stale = true;
        l.last_stale_pub = now;
        bus::Measurement m;
        m.axis = static_cast<int>(i);
        m.sequence = l.last.sequence;
        m.counter = l.last.counter;
        m.t_capture_mono_ns = l.last.t_capture_mono_ns;
        m.t_capture_wall_ns = l.last.t_capture_wall_ns;
        m.t_result_mono_ns = now;
        m.status = bus::kStatusStale | (l.last.status & ~bus::kStatusOk);
        const CameraState cs = axes_[i]->cameraState();
        if (cs != CameraState::kStreaming) m.status |= bus::kStatusCameraFault;
        if (!axes_[i]->hasCalibration()) m.status |= bus::kStatusCalibrationMissing;
        publish(m);
      }
    }
    // Fixed-period CAN publishing of the latest measurement.
    if (can_ && encoder_ && cfg_.can.encoder.publish_period_ms > 0 &&
        now - l.last_periodic_pub >= std::int64_t{cfg_.can.encoder.publish_period_ms} * 1'000'000) {
      l.last_periodic_pub = now;
      for (const auto& fr : encoder_->encode(l.last)) can_->write(fr);
    }
  }
  // Watchdog: only while every measure thread makes progress (its loop wakes
  // at least every 100 ms even without frames) and this loop runs.
  if (watchdog_usec_ > 0 && (now - last_watchdog_) / 1000 >= watchdog_usec_ / 2) {
    bool progress = true;
    for (size_t i = 0; i < axes_.size(); ++i) {
      const std::uint64_t hb = axes_[i]->stats().heartbeat;
      if (hb == last_heartbeat_[i]) progress = false;
      last_heartbeat_[i] = hb;
    }
    if (progress) sd_notify(0, "WATCHDOG=1");
    last_watchdog_ = now;
  }
  if (now - last_status_ > 1'000'000'000) {
    last_status_ = now;
    sd_notify(0, ("STATUS=" + statusText()).c_str());
  }
}

std::string Daemon::statusText() const {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(3);
  for (size_t i = 0; i < axes_.size(); ++i) {
    const auto& l = live_[i];
    if (i) o << "; ";
    o << axes_[i]->config().name << ": ";
    if (l.stale)
      o << "stale (" << cameraStateName(axes_[i]->cameraState()) << ")";
    else if (l.last.valid)
      o << l.last.angle_deg << " deg";
    else
      o << "no angle (status 0x" << std::hex << l.last.status << std::dec << ")";
    if (l.mismatch_alarm) o << ", ALARM: calibration no longer fits (camera moved?)";
  }
  return o.str();
}

void Daemon::reload() {
  sd_notify(0, "RELOADING=1");
  for (size_t i = 0; i < axes_.size(); ++i) {
    const AxisConfig& a = axes_[i]->config();
    auto calib = loadCalibration(a);
    if (calib) {
      axes_[i]->setCalibration(calib.value());
      logLine("axis " + a.name + ": calibration reloaded from " + a.calibration_path);
    } else {
      logLine("axis " + a.name + ": reload refused: " + calib.error() +
              (axes_[i]->hasCalibration() ? "; the last good calibration stays in use" : ""));
    }
    settings_[i] = loadState(cfg_, a);
    axes_[i]->setTare(settings_[i].tare_deg, settings_[i].direction);
    axes_[i]->setEnabled(settings_[i].enabled);
  }
  sd_notify(0, ("READY=1\nSTATUS=" + statusText()).c_str());
}

void Daemon::applyTare(int axis, std::optional<double> reference_deg,
                       std::optional<double> offset_deg, std::optional<int> direction,
                       std::optional<bool> enabled) {
  if (axis < 0 || axis >= static_cast<int>(axes_.size())) return;
  AxisSettingsState& s = settings_[axis];
  if (direction) s.direction = *direction >= 0 ? 1 : -1;
  if (offset_deg) s.tare_deg = *offset_deg;
  if (reference_deg) {
    const double raw = axes_[axis]->lastRawAngleDeg();
    if (!std::isfinite(raw)) {
      logLine("axis " + axes_[axis]->config().name + ": tare refused: no angle measured yet");
      return;
    }
    // output = direction * (raw - tare) = reference  =>  tare = raw - reference / direction
    s.tare_deg = raw - *reference_deg * s.direction;
  }
  if (enabled) s.enabled = *enabled;
  axes_[axis]->setTare(s.tare_deg, s.direction);
  axes_[axis]->setEnabled(s.enabled);
  saveState(cfg_, axes_[axis]->config(), s);
  if (modbus_) modbus_->setAxisSettings(axis, {s.tare_deg, s.direction, s.enabled});
  logLine("axis " + axes_[axis]->config().name + ": tare " + std::to_string(s.tare_deg) +
          " deg, direction " + std::to_string(s.direction) + (s.enabled ? "" : ", disabled"));
}

void Daemon::handleCanCommands() {
  for (int k = 0; k < 64 && can_; ++k) {  // bounded per wake-up
    auto rx = can_->receive();
    if (!rx) break;
    auto cmd = encoder_->decodeCommand(rx->frame);
    if (!cmd) continue;
    using Code = bus::can::CanCommand::Code;
    switch (cmd->code) {
      case Code::kTare:
        applyTare(cmd->axis, cmd->reference_deg, {}, {}, {});
        break;
      case Code::kClearTare:
        applyTare(cmd->axis, {}, 0.0, {}, {});
        break;
      case Code::kEnable:
        applyTare(cmd->axis, {}, {}, {}, true);
        break;
      case Code::kDisable:
        applyTare(cmd->axis, {}, {}, {}, false);
        break;
    }
  }
}

void Daemon::handleModbusCommands() {
  std::uint64_t n;
  (void)!read(modbus_->commandFd(), &n, sizeof n);
  using K = bus::modbus::CommandKind;
  for (const auto& c : modbus_->takeCommands()) {
    switch (c.kind) {
      case K::kTare:
        applyTare(c.axis, 0.0, {}, {}, {});
        break;
      case K::kSetTareOffset:
        applyTare(c.axis, {}, c.value, {}, {});
        break;
      case K::kSetDirection:
        applyTare(c.axis, {}, {}, static_cast<int>(c.value), {});
        break;
      case K::kSetEnabled:
        applyTare(c.axis, {}, {}, {}, c.value != 0);
        break;
      default:
        break;
    }
  }
}

int Daemon::run() {
  if (!setup()) return 1;
  sd_notify(0, "STATUS=starting cameras");
  bool running = true;
  while (running) {
    std::vector<pollfd> fds = {
        {signal_fd_, POLLIN, 0}, {event_fd_, POLLIN, 0}, {timer_fd_, POLLIN, 0}};
    const int can_fd = can_ ? can_->receiveFd() : -1;
    const int mb_fd = modbus_ ? modbus_->commandFd() : -1;
    if (can_fd >= 0) fds.push_back({can_fd, POLLIN, 0});
    if (mb_fd >= 0) fds.push_back({mb_fd, POLLIN, 0});
    if (poll(fds.data(), fds.size(), 1000) < 0) {
      if (errno == EINTR) continue;
      logLine(std::string("poll: ") + std::strerror(errno));
      break;
    }
    if (fds[0].revents & POLLIN) {
      signalfd_siginfo si;
      while (read(signal_fd_, &si, sizeof si) == sizeof si) {
        if (si.ssi_signo == SIGHUP)
          reload();
        else
          running = false;
      }
    }
    if (fds[1].revents & POLLIN) drain();
    if (fds[2].revents & POLLIN) tick();
    for (size_t k = 3; k < fds.size(); ++k) {
      if (!(fds[k].revents & POLLIN)) continue;
      if (fds[k].fd == can_fd)
        handleCanCommands();
      else if (fds[k].fd == mb_fd)
        handleModbusCommands();
    }
  }
  sd_notify(0, "STOPPING=1");
  for (auto& a : axes_) a->stop();
  drain();
  if (modbus_) modbus_->stop();
  if (session_) std::fclose(session_);
  logLine("stopped");
  return 0;
}

}  // namespace

int runDaemon(const DaemonConfig& config) {
  Daemon d(config);
  return d.run();
}

int goniodMain(int argc, char** argv) {
  std::string config = "/etc/goniod/goniod.yaml";
  bool check_only = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--config" || a == "-c") && i + 1 < argc) {
      config = argv[++i];
    } else if (a == "--check-config" && i + 1 < argc) {
      config = argv[++i];
      check_only = true;
    } else if (a == "--help" || a == "-h") {
      std::printf(
          "goniod: the gonio measurement daemon\n"
          "usage: goniod [--config FILE]      run (default /etc/goniod/goniod.yaml)\n"
          "       goniod --check-config FILE  validate FILE and its calibrations, then exit\n"
          "Signals: SIGHUP reloads calibrations and state; SIGTERM/SIGINT stop.\n");
      return 0;
    } else {
      std::fprintf(stderr, "goniod: unknown argument '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  auto cfg = loadConfig(config);
  if (!cfg) {
    std::fprintf(stderr, "goniod: %s\n", cfg.error().c_str());
    return 1;
  }
  if (check_only) {
    int bad = 0;
    for (size_t i = 0; i < cfg->axes.size() && !bad; ++i) {
      const AxisConfig& a = cfg->axes[i];
      auto c = loadCalibration(a);
      if (!c) {
        std::fprintf(stderr, "goniod: %s: axes[%zu].calibration (axis %s): %s\n", cfg->path.c_str(),
                     i, a.name.c_str(), c.error().c_str());
        ++bad;
      }
    }
    if (bad) return 1;
    std::printf("%s: ok (%zu axis%s)\n", config.c_str(), cfg->axes.size(),
                cfg->axes.size() == 1 ? "" : "es");
    return 0;
  }
  return runDaemon(cfg.value());
}

}  // namespace gonio::daemon
