#include "gonio/daemon/command_dispatch.h"

#include <cmath>

namespace gonio::daemon {

Command Command::tareHere(int axis, double reference_deg) {
  Command c;
  c.axis = axis;
  c.reference_deg = reference_deg;
  return c;
}

Command Command::setTareOffset(int axis, double tare_offset_deg) {
  Command c;
  c.axis = axis;
  c.tare_offset_deg = tare_offset_deg;
  return c;
}

Command Command::setDirection(int axis, int direction) {
  Command c;
  c.axis = axis;
  c.direction = direction;
  return c;
}

Command Command::setEnabled(int axis, bool enabled) {
  Command c;
  c.axis = axis;
  c.enabled = enabled;
  return c;
}

std::optional<Command> commandFromCan(const bus::can::CanCommand& c) {
  using Code = bus::can::CanCommand::Code;
  switch (c.code) {
    case Code::kTare:
      return Command::tareHere(c.axis, c.reference_deg);
    case Code::kClearTare:
      return Command::setTareOffset(c.axis, 0.0);
    case Code::kEnable:
      return Command::setEnabled(c.axis, true);
    case Code::kDisable:
      return Command::setEnabled(c.axis, false);
  }
  return std::nullopt;  // decodeCommand() gives only the codes above
}

std::optional<Command> commandFromModbus(const bus::modbus::ModbusCommand& c) {
  using K = bus::modbus::CommandKind;
  switch (c.kind) {
    case K::kTare:
      return Command::tareHere(c.axis, 0.0);
    case K::kSetTareOffset:
      return Command::setTareOffset(c.axis, c.value);
    case K::kSetDirection:
      return Command::setDirection(c.axis, static_cast<int>(c.value));
    case K::kSetEnabled:
      return Command::setEnabled(c.axis, c.value != 0);
  }
  return std::nullopt;
}

CommandDispatcher::CommandDispatcher(std::vector<std::string> axis_names, RawAngle raw_angle)
    : names_(std::move(axis_names)), states_(names_.size()), raw_angle_(std::move(raw_angle)) {}

io::Result<CommandResult> CommandDispatcher::dispatch(const Command& c) {
  if (c.axis < 0 || c.axis >= axisCount())
    return io::Error{
        "command for axis " + std::to_string(c.axis) + " refused: there " +
        (axisCount() == 1 ? "is 1 axis" : "are " + std::to_string(axisCount()) + " axes") +
        " (0.." + std::to_string(axisCount() - 1) + ")"};
  const std::string& name = names_[static_cast<size_t>(c.axis)];
  AxisState s = state(c.axis);  // changed as a whole or not at all
  if (c.direction) s.direction = *c.direction >= 0 ? 1 : -1;
  if (c.tare_offset_deg) s.tare_deg = *c.tare_offset_deg;
  if (c.reference_deg) {
    const double raw = raw_angle_(c.axis);
    if (!std::isfinite(raw))
      return io::Error{"axis " + name + ": tare refused: no angle measured yet"};
    // output = direction * (raw - tare) = reference  =>  tare = raw - reference / direction
    s.tare_deg = raw - *c.reference_deg * s.direction;
  }
  if (c.enabled) s.enabled = *c.enabled;
  setState(c.axis, s);
  return CommandResult{c.axis, s,
                       "axis " + name + ": tare " + std::to_string(s.tare_deg) +
                           " deg, direction " + std::to_string(s.direction) +
                           (s.enabled ? "" : ", disabled")};
}

}  // namespace gonio::daemon
