// The state an operator sets on an axis at run time (tare, direction, enable)
// and its files in state_dir, one per axis: written atomically (no half
// file after a power cut), read back at start-up and on SIGHUP, so the
// settings survive restarts. A file that cannot be trusted is refused with a
// message naming the file, the key and the value, never half-applied.
#pragma once

#include <string>

#include "gonio/io/result.h"

namespace gonio::daemon {

struct AxisState {
  double tare_deg = 0;  // output = direction * (raw - tare)
  int direction = 1;    // +1 or -1
  bool enabled = true;
  bool operator==(const AxisState&) const = default;
};

// The largest tare a state file may hold: the bound a Modbus write of the
// tare offset has (register 34, |value| <= 360).
inline constexpr double kMaxTareDeg = 360.0;

// The file's text and its parser (separate from the file system for tests).
std::string formatAxisState(const AxisState& s);
// As strict as the Modbus writes: tare_deg finite with |tare| <= kMaxTareDeg,
// direction 1 or -1, enabled true or false; an unknown or repeated key is
// refused (a misspelt `tare` must not silently mean tare 0). Missing keys take
// their defaults (`default_direction` for direction); `what` names the source
// in messages.
io::Result<AxisState> parseAxisState(const std::string& text, const std::string& what,
                                     int default_direction);

// What start-up found for an axis. `trusted` false: neither the state file
// nor goniod's own last copy of it could be trusted, and `state` holds the
// defaults; the axis must publish no angle until a valid state is set.
struct StartState {
  AxisState state;
  bool trusted = true;
  std::string note;  // what was refused and what is used instead; empty if nothing was
};

class StateStore {
 public:
  explicit StateStore(std::string state_dir) : dir_(std::move(state_dir)) {}

  // <state_dir>/<axis>.state.yaml
  std::string path(const std::string& axis) const;
  // <state_dir>/<axis>.state.yaml.bak: goniod's copy of the last state it
  // wrote, for start-up when the state file itself cannot be trusted.
  std::string backupPath(const std::string& axis) const;
  // No file yet: the defaults (tare 0, `default_direction`, enabled).
  io::Result<AxisState> load(const std::string& axis, int default_direction) const;
  // The state file; if it is refused, the backup copy; if that is refused
  // or missing too, the defaults marked untrusted.
  StartState loadAtStart(const std::string& axis, int default_direction) const;
  // Creates state_dir if needed; writes the state file, then its backup, each
  // atomically; the message names the file on failure.
  io::Status save(const std::string& axis, const AxisState& s) const;

 private:
  std::string dir_;
};

}  // namespace gonio::daemon
