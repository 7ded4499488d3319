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

// The file's text and its parser (separate from the file system for tests).
std::string formatAxisState(const AxisState& s);
// Missing keys take their defaults (`default_direction` for direction);
// `what` names the source in messages.
io::Result<AxisState> parseAxisState(const std::string& text, const std::string& what,
                                     int default_direction);

class StateStore {
 public:
  explicit StateStore(std::string state_dir) : dir_(std::move(state_dir)) {}

  // <state_dir>/<axis>.state.yaml
  std::string path(const std::string& axis) const;
  // No file yet: the defaults (tare 0, `default_direction`, enabled).
  io::Result<AxisState> load(const std::string& axis, int default_direction) const;
  // Creates state_dir if needed; the message names the file on failure.
  io::Status save(const std::string& axis, const AxisState& s) const;

 private:
  std::string dir_;
};

}  // namespace gonio::daemon
