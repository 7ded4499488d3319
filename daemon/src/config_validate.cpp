// The config structs' validate(): every check of a value, with the key as
// goniod.yaml spells it and the bad value (loadConfig only maps keys).
#include <regex>
#include <set>

#include "gonio/daemon/config.h"

namespace gonio::daemon {
namespace {

io::Status problem(const std::string& key, const std::string& what) {
  return io::Error{key + ": " + what};
}

// A nested struct's problem, its message under `key` ("" = fine).
io::Status under(const std::string& key, const std::string& why) {
  if (why.empty()) return io::okStatus();
  return problem(key, why);
}

io::Status firstProblem(std::initializer_list<io::Status> checks) {
  for (const io::Status& s : checks)
    if (!s) return s;
  return io::okStatus();
}

}  // namespace

io::Status AxisConfig::validate() const {
  if (!std::regex_match(name, std::regex("[a-z0-9_-]{1,32}")))
    return problem("name", "must be 1-32 characters of a-z, 0-9, _ and -, not '" + name + "'");
  if (calibration_path.empty())
    return problem("calibration",
                   "is required (an axis calibration file from gonio calibrate axis)");
  if (direction != 1 && direction != -1)
    return problem("direction", "must be 1 or -1, not " + std::to_string(direction));
  if (mismatch_alarm_frames < 1 || mismatch_alarm_frames > 1000)
    return problem("mismatch_alarm_frames", "must be 1..1000 (consecutive frames), not " +
                                                std::to_string(mismatch_alarm_frames));
  if (camera.backend == "synthetic" && scene_path.empty())
    return problem("camera.synthetic.scene",
                   "is required for the synthetic camera (an axis calibration file describing "
                   "the scene)");
  return firstProblem({under("camera", camera.validate()), under("estimator", estimator.validate()),
                       under("rate", rate.validate()), under("detector", tracker.validate())});
}

io::Status CanOutputConfig::validate() const {
  if (transport != "log" && transport != "socketcan")
    return problem("outputs.can.transport",
                   "must be 'log' (candump file) or 'socketcan', not '" + transport + "'");
  if (!enabled) return io::okStatus();
  return under("outputs.can", encoder.validate());
}

io::Status ModbusOutputConfig::validate() const {
  if (!enabled) return io::okStatus();
  return under("outputs.modbus", server.validate());
}

std::vector<std::string> DaemonConfig::problems() const {
  std::vector<std::string> found;
  auto note = [&found](const io::Status& s) {
    if (!s) found.push_back(s.error());
  };
  if (stale_timeout_ms < 10 || stale_timeout_ms > 60000)
    note(problem("stale_timeout_ms",
                 "must be between 10 and 60000 ms, not " + std::to_string(stale_timeout_ms)));
  if (axes.empty()) {
    note(problem("axes", "must be a list of at least one axis"));
  } else if (axes.size() > static_cast<size_t>(bus::can::kMaxAxes)) {
    note(problem("axes", "at most " + std::to_string(bus::can::kMaxAxes) + " axes, not " +
                             std::to_string(axes.size())));
  } else {
    std::set<std::string> names;
    for (size_t i = 0; i < axes.size(); ++i) {
      const std::string key = "axes[" + std::to_string(i) + "]";
      if (auto s = axes[i].validate(); !s)
        note(io::Error{key + "." + s.error()});
      else if (!names.insert(axes[i].name).second)
        note(problem(key + ".name", "'" + axes[i].name + "' is used by another axis"));
    }
  }
  note(can.validate());
  note(modbus.validate());
  return found;
}

io::Status DaemonConfig::validate() const {
  const std::vector<std::string> found = problems();
  if (found.empty()) return io::okStatus();
  return io::Error{found.front()};
}

}  // namespace gonio::daemon
