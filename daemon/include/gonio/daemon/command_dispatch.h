// Operator commands (tare, zero offset, direction, enable) from any bus, as
// one struct with named fields, and the dispatcher that turns a command into
// the new state of its axis and the reply goniod logs. No bus, runner or file
// here: the Daemon applies the result (runner, state file, Modbus registers).
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "gonio/bus/can/encoder.h"
#include "gonio/bus/modbus/register_map.h"
#include "gonio/daemon/state_store.h"
#include "gonio/io/result.h"

namespace gonio::daemon {

// Every field that is set is a change (applied in this order); unset stay.
struct Command {
  int axis = 0;
  std::optional<int> direction;           // >= 0: +1, < 0: -1
  std::optional<double> tare_offset_deg;  // the raw angle that shall read 0
  std::optional<double> reference_deg;    // tare here: the current position shall read this
  std::optional<bool> enabled;

  // One change each (a command that says what it does where it is made).
  static Command tareHere(int axis, double reference_deg);
  static Command setTareOffset(int axis, double tare_offset_deg);
  static Command setDirection(int axis, int direction);
  static Command setEnabled(int axis, bool enabled);
};

// The bus commands in these terms: CAN "clear tare" is offset 0, Modbus
// "tare" is zero here (reference 0).
std::optional<Command> commandFromCan(const bus::can::CanCommand& c);
std::optional<Command> commandFromModbus(const bus::modbus::ModbusCommand& c);

struct CommandResult {
  int axis = 0;
  AxisState state;    // the axis's state now in effect
  std::string reply;  // one line for the log, naming the axis
};

class CommandDispatcher {
 public:
  // The last raw (calibration-frame) angle of an axis, NaN if none yet.
  using RawAngle = std::function<double(int axis)>;

  CommandDispatcher(std::vector<std::string> axis_names, RawAngle raw_angle);

  int axisCount() const { return static_cast<int>(names_.size()); }
  const AxisState& state(int axis) const { return states_.at(static_cast<size_t>(axis)); }
  void setState(int axis, const AxisState& s) { states_.at(static_cast<size_t>(axis)) = s; }

  // Unknown axis, or a tare before any angle was measured: refused with a
  // message and no change at all.
  io::Result<CommandResult> dispatch(const Command& c);

 private:
  std::vector<std::string> names_;
  std::vector<AxisState> states_;
  RawAngle raw_angle_;
};

}  // namespace gonio::daemon
