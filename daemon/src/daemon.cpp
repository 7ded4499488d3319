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

#include <cstdio>
#include <cstring>
#include <memory>
#include <mutex>
#include <sstream>
#include <vector>

#include "gonio/base/clock.h"
#include "gonio/bus/can/socketcan.h"
#include "gonio/camera/factory.h"
#include "gonio/daemon/axis_runner.h"
#include "gonio/daemon/command_dispatch.h"
#include "gonio/daemon/session_log.h"
#include "gonio/daemon/staleness.h"
#include "gonio/daemon/state_store.h"
#include "gonio/io/calibration_file.h"

namespace gonio::daemon {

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

namespace {

void logLine(const std::string& s) {
  std::fprintf(stderr, "goniod: %s\n", s.c_str());
  std::fflush(stderr);
}

class Daemon {
 public:
  explicit Daemon(const DaemonConfig& cfg);
  int run();

 private:
  // setup(), stage by stage; each logs why it failed.
  bool setup();
  bool openEventDescriptors();
  bool openCan();
  bool openModbus();
  bool openSessionLog();
  bool makeAxes();
  void startAxes();

  void onMeasurement(const bus::Measurement& m);  // measure threads
  void drain();                                   // event loop
  void noteMeasurement(bus::Measurement* m);
  void publish(const bus::Measurement& m);
  void tick();
  void logDroppedMeasurements();
  void checkStale(size_t axis, std::int64_t now);
  void feedWatchdog(std::int64_t now);
  void reload();
  AxisState loadState(const AxisConfig& a);
  void applyState(int axis, const AxisState& s);
  void clearStateRefused(size_t axis, const std::string& why);
  void execute(const std::vector<Command>& batch);
  std::vector<Command> takeModbusCommands();
  void handleCanCommands();
  void handleModbusCommands();
  void shutdown();
  std::string statusText() const;

  const DaemonConfig& cfg_;
  StateStore store_;
  CommandDispatcher dispatcher_;
  std::vector<std::unique_ptr<AxisRunner>> axes_;
  std::unique_ptr<bus::can::CanEncoder> encoder_;
  std::unique_ptr<bus::can::CanTransport> can_;
  std::unique_ptr<bus::modbus::ModbusServer> modbus_;
  std::unique_ptr<SessionLog> session_;

  int event_fd_ = -1, timer_fd_ = -1, signal_fd_ = -1;
  std::mutex mu_;                         // guards pending_
  std::deque<bus::Measurement> pending_;  // measure threads -> loop
  static constexpr size_t kPendingMax = 1024;
  std::uint64_t pending_dropped_ = 0;  // under mu_
  std::uint64_t pending_dropped_logged_ = 0;

  struct AxisLive {
    explicit AxisLive(std::int64_t stale_timeout_ns) : staleness(stale_timeout_ns) {}
    bus::Measurement last;  // last published
    StalenessTracker staleness;
    std::int64_t last_periodic_pub = 0;
    bool mismatch_alarm = false;  // CalibrationMismatch bit of the last measurement
  };
  std::vector<AxisLive> live_;
  std::vector<std::uint64_t> last_heartbeat_;
  // Per axis: its state file (and goniod's copy) were refused at start-up and
  // no state has been set since; every message carries StateRefused.
  std::vector<char> state_refused_;
  bool ready_sent_ = false;
  std::int64_t watchdog_usec_ = 0, last_watchdog_ = 0, last_status_ = 0;
};

std::vector<std::string> axisNames(const DaemonConfig& cfg) {
  std::vector<std::string> names;
  for (const AxisConfig& a : cfg.axes) names.push_back(a.name);
  return names;
}

Daemon::Daemon(const DaemonConfig& cfg)
    : cfg_(cfg), store_(cfg.state_dir), dispatcher_(axisNames(cfg), [this](int axis) {
        return axes_[static_cast<size_t>(axis)]->lastRawAngleDeg();
      }) {}

bool Daemon::setup() {
  if (!openEventDescriptors() || !openCan() || !openModbus() || !openSessionLog() || !makeAxes())
    return false;
  startAxes();
  std::uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) > 0) watchdog_usec_ = static_cast<std::int64_t>(usec);
  return true;
}

// The loop's wake-ups: measurements (eventfd), the 10 ms tick (timerfd) and
// signals (signalfd, blocked before any thread starts so all inherit it).
bool Daemon::openEventDescriptors() {
  event_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  timer_fd_ = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
  sigset_t mask;
  sigemptyset(&mask);
  sigaddset(&mask, SIGHUP);
  sigaddset(&mask, SIGTERM);
  sigaddset(&mask, SIGINT);
  pthread_sigmask(SIG_BLOCK, &mask, nullptr);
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
  return true;
}

bool Daemon::openCan() {
  if (!cfg_.can.enabled) return true;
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
  if (!can_) logLine("CAN: " + why);
  return can_ != nullptr;
}

bool Daemon::openModbus() {
  if (!cfg_.modbus.enabled) return true;
  modbus_ = std::make_unique<bus::modbus::ModbusServer>(cfg_.modbus.server);
  if (modbus_->start()) return true;
  logLine("Modbus: " + modbus_->error());
  return false;
}

bool Daemon::openSessionLog() {
  if (cfg_.session_log.empty()) return true;
  std::string note;
  auto log = SessionLog::open(cfg_.session_log, &note);
  if (!log) {
    logLine(log.error());
    return false;
  }
  if (!note.empty()) logLine(note);
  session_ = std::move(log.value());
  return true;
}

// One runner per axis, with its calibration (an axis without a valid one
// runs and reports CalibrationMissing until SIGHUP loads one) and its state.
bool Daemon::makeAxes() {
  for (size_t i = 0; i < cfg_.axes.size(); ++i) {
    const AxisConfig& a = cfg_.axes[i];
    std::string why;
    auto cam = camera::makeCamera(a.camera, &why);
    if (!cam) {
      logLine("axis " + a.name + ": camera: " + why);
      return false;
    }
    axes_.push_back(
        std::make_unique<AxisRunner>(static_cast<int>(i), a, std::move(cam),
                                     [this](const bus::Measurement& m) { onMeasurement(m); }));
    auto calib = loadCalibration(a);
    if (calib)
      axes_.back()->setCalibration(calib.value());
    else
      logLine("axis " + a.name + ": " + calib.error() +
              "; no angle until a valid calibration is loaded (SIGHUP)");
    applyState(static_cast<int>(i), loadState(a));
  }
  return true;
}

void Daemon::startAxes() {
  const std::int64_t stale_ns = std::int64_t{cfg_.stale_timeout_ms} * 1'000'000;
  live_.assign(axes_.size(), AxisLive(stale_ns));
  last_heartbeat_.assign(axes_.size(), 0);
  const std::int64_t now = base::monotonicNs();
  for (auto& l : live_) l.staleness.start(now);
  for (auto& r : axes_) {
    std::string why;
    if (!r->start(&why))
      logLine("axis " + r->config().name + ": camera: " + why +
              " (camera fault; retrying every second)");
  }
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
  // t_published: after the CAN write and the Modbus update (latency benchmarks).
  if (session_) session_->write(m, base::monotonicNs());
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
    noteMeasurement(&m);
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

// Freshness, the mismatch alarm's edges (logged) and the camera fault bit.
void Daemon::noteMeasurement(bus::Measurement* m) {
  AxisLive& l = live_[m->axis];
  const std::string& name = axes_[m->axis]->config().name;
  if (l.staleness.onMeasurement(m->valid, m->t_capture_mono_ns))
    logLine("axis " + name + ": measuring again");
  const bool alarm = (m->status & bus::kStatusCalibrationMismatch) != 0;
  if (alarm != l.mismatch_alarm)
    logLine("axis " + name +
            (alarm ? ": ALARM: the calibration no longer fits the images (camera moved, zoomed or "
                     "rolled since calibration?); no angle until it fits again or a new "
                     "calibration is loaded"
                   : ": the calibration fits the images again; alarm cleared"));
  l.mismatch_alarm = alarm;
  // A camera fault rides on every message of that axis until it clears.
  const CameraState cs = axes_[m->axis]->cameraState();
  if (cs == CameraState::kFailed || cs == CameraState::kEnded) m->status |= bus::kStatusCameraFault;
  if (state_refused_[m->axis]) {
    m->status = (m->status | bus::kStatusStateRefused) & ~std::uint16_t{bus::kStatusOk};
    m->valid = false;
  }
}

void Daemon::clearStateRefused(size_t axis, const std::string& why) {
  if (!state_refused_[axis]) return;
  state_refused_[axis] = 0;
  logLine("axis " + axes_[axis]->config().name + ": " + why + "; measuring with tare " +
          std::to_string(dispatcher_.state(static_cast<int>(axis)).tare_deg) + " deg");
}

void Daemon::tick() {
  std::uint64_t n;
  (void)!read(timer_fd_, &n, sizeof n);
  const std::int64_t now = base::monotonicNs();
  for (size_t i = 0; i < axes_.size(); ++i) {
    checkStale(i, now);
    // Fixed-period CAN publishing of the latest measurement.
    AxisLive& l = live_[i];
    if (can_ && encoder_ && cfg_.can.encoder.publish_period_ms > 0 &&
        now - l.last_periodic_pub >= std::int64_t{cfg_.can.encoder.publish_period_ms} * 1'000'000) {
      l.last_periodic_pub = now;
      for (const auto& fr : encoder_->encode(l.last)) can_->write(fr);
    }
  }
  feedWatchdog(now);
  if (now - last_status_ > 1'000'000'000) {
    last_status_ = now;
    sd_notify(0, ("STATUS=" + statusText()).c_str());
    if (session_) session_->flush();  // a killed goniod loses at most a second of rows
    logDroppedMeasurements();
  }
}

// Measurements the event loop could not take in time (the pending queue was
// full) never reached the buses or the session log: say so, once a second.
void Daemon::logDroppedMeasurements() {
  std::uint64_t dropped;
  {
    std::lock_guard lock(mu_);
    dropped = pending_dropped_;
  }
  if (dropped == pending_dropped_logged_) return;
  logLine(std::to_string(dropped - pending_dropped_logged_) +
          " measurements dropped: the event loop fell behind the measure threads (" +
          std::to_string(dropped) + " since start)");
  pending_dropped_logged_ = dropped;
}

void Daemon::checkStale(size_t axis, std::int64_t now) {
  AxisLive& l = live_[axis];
  const AxisRunner& r = *axes_[axis];
  const auto verdict = l.staleness.check(now);
  if (verdict == StalenessTracker::Verdict::kFresh || verdict == StalenessTracker::Verdict::kQuiet)
    return;
  if (verdict == StalenessTracker::Verdict::kBecameStale)
    logLine("axis " + r.config().name + ": stale (" + cameraStateName(r.cameraState()) + ")");
  publish(staleMeasurement(l.last, static_cast<int>(axis), now,
                           r.cameraState() == CameraState::kStreaming, r.hasCalibration()));
}

// Watchdog: only while every measure thread makes progress (its loop wakes
// at least every 100 ms even without frames) and this loop runs.
void Daemon::feedWatchdog(std::int64_t now) {
  if (watchdog_usec_ <= 0 || (now - last_watchdog_) / 1000 < watchdog_usec_ / 2) return;
  bool progress = true;
  for (size_t i = 0; i < axes_.size(); ++i) {
    const std::uint64_t hb = axes_[i]->stats().heartbeat;
    if (hb == last_heartbeat_[i]) progress = false;
    last_heartbeat_[i] = hb;
  }
  if (progress) sd_notify(0, "WATCHDOG=1");
  last_watchdog_ = now;
}

std::string Daemon::statusText() const {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(3);
  for (size_t i = 0; i < axes_.size(); ++i) {
    const auto& l = live_[i];
    if (i) o << "; ";
    o << axes_[i]->config().name << ": ";
    if (l.staleness.stale())
      o << "stale (" << cameraStateName(axes_[i]->cameraState()) << ")";
    else if (l.last.valid)
      o << l.last.angle_deg << " deg";
    else
      o << "no angle (status 0x" << std::hex << l.last.status << std::dec << ")";
    if (l.mismatch_alarm) o << ", ALARM: calibration no longer fits (camera moved?)";
    if (state_refused_[i]) o << ", state file refused (set the tare or reload)";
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
    // A state file refused on reload leaves the state in use (as for a
    // calibration): falling back to the defaults would move every angle by
    // the tare while it stays marked ok.
    if (auto s = store_.load(a.name, a.direction); s) {
      applyState(static_cast<int>(i), s.value());
      clearStateRefused(i, "a valid state file was reloaded");
    } else
      logLine(s.error() + "; state file refused on reload: the state in use stays (tare " +
              std::to_string(dispatcher_.state(static_cast<int>(i)).tare_deg) + " deg)");
  }
  sd_notify(0, ("READY=1\nSTATUS=" + statusText()).c_str());
}

// A state file that cannot be trusted is not half-applied: goniod's own last
// copy is used, or, without one, the axis publishes no angle (StateRefused)
// until a command or a reload sets a state: a tare of 0 could be wrong.
AxisState Daemon::loadState(const AxisConfig& a) {
  const StartState s = store_.loadAtStart(a.name, a.direction);
  if (!s.note.empty()) logLine("axis " + a.name + ": " + s.note);
  state_refused_.push_back(!s.trusted);
  return s.state;
}

// The state in effect everywhere: dispatcher, runner and Modbus registers.
void Daemon::applyState(int axis, const AxisState& s) {
  dispatcher_.setState(axis, s);
  axes_[static_cast<size_t>(axis)]->setTare(s.tare_deg, s.direction);
  axes_[static_cast<size_t>(axis)]->setEnabled(s.enabled);
  if (modbus_) modbus_->setAxisSettings(axis, {s.tare_deg, s.direction, s.enabled});
}

// Applies a batch of commands in order, then persists and logs each axis
// they changed once: a client writing as fast as it can costs one state
// file write and one log line per axis and wake-up, not one per command.
void Daemon::execute(const std::vector<Command>& batch) {
  std::vector<std::string> replies(axes_.size());
  std::vector<int> count(axes_.size(), 0);
  for (const Command& c : batch) {
    auto r = dispatcher_.dispatch(c);
    if (!r) {
      logLine(r.error());
      continue;
    }
    applyState(r->axis, r->state);
    replies[static_cast<size_t>(r->axis)] = r->reply;
    ++count[static_cast<size_t>(r->axis)];
  }
  for (size_t i = 0; i < axes_.size(); ++i) {
    if (count[i] == 0) continue;
    if (auto st = store_.save(axes_[i]->config().name, dispatcher_.state(static_cast<int>(i))); !st)
      logLine(st.error());
    logLine(replies[i] + (count[i] > 1 ? " (" + std::to_string(count[i]) + " commands)" : ""));
    clearStateRefused(i, "a command set the state");
  }
}

void Daemon::handleCanCommands() {
  std::vector<Command> batch;
  for (int k = 0; k < 64 && can_; ++k) {  // bounded per wake-up
    auto rx = can_->receive();
    if (!rx) break;
    if (auto frame = encoder_->decodeCommand(rx->frame))
      if (auto cmd = commandFromCan(*frame)) batch.push_back(*cmd);
  }
  execute(batch);
}

std::vector<Command> Daemon::takeModbusCommands() {
  std::vector<Command> batch;
  for (const auto& c : modbus_->takeCommands())
    if (auto cmd = commandFromModbus(c)) batch.push_back(*cmd);
  return batch;
}

void Daemon::handleModbusCommands() {
  std::uint64_t n;
  (void)!read(modbus_->commandFd(), &n, sizeof n);
  execute(takeModbusCommands());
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
  shutdown();
  return 0;
}

// Every command a client was told was accepted is applied and persisted
// before goniod exits: the Modbus server stops taking requests first, then
// its queue and the CAN frames already received are executed.
void Daemon::shutdown() {
  sd_notify(0, "STOPPING=1");
  if (modbus_) {
    modbus_->stop();
    execute(takeModbusCommands());
  }
  if (can_) handleCanCommands();
  for (auto& a : axes_) a->stop();
  drain();
  session_.reset();
  logLine("stopped");
}

}  // namespace

int runDaemon(const DaemonConfig& config) {
  Daemon d(config);
  return d.run();
}

}  // namespace gonio::daemon
