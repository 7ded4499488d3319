// goniod: runs every configured axis and publishes each measurement on the
// configured buses. One event loop (poll) owns publishing, bus commands,
// staleness, signals (SIGHUP reload, SIGTERM/SIGINT stop) and systemd
// notification; the measure threads never wait on it.
#pragma once

#include <memory>
#include <string>

#include "gonio/daemon/config.h"
#include "gonio/io/result.h"
#include "gonio/vision/axis_calibration.h"

namespace gonio::daemon {

// Runs until SIGTERM/SIGINT. Returns the process exit code; errors go to
// stderr (the journal under systemd), one line each.
int runDaemon(const DaemonConfig& config);

// Loads and checks an axis calibration for `axis` (its size and target
// against a synthetic camera's scene); the message names the file.
io::Result<std::shared_ptr<const vision::AxisCalibration>> loadCalibration(const AxisConfig& axis);

// goniod's command line: `goniod [--config FILE]`, `goniod --check-config FILE`.
int goniodMain(int argc, char** argv);

}  // namespace gonio::daemon
