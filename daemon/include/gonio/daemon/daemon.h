// goniod: runs every configured axis and publishes each measurement on the
// configured buses. One event loop (poll) owns publishing, bus commands,
// staleness, signals (SIGHUP reload, SIGTERM/SIGINT stop) and systemd
// notification; the measure threads never wait on it.
#pragma once

#include <string>

#include "gonio/daemon/config.h"

namespace gonio::daemon {

// Runs until SIGTERM/SIGINT. Returns the process exit code; errors go to
// stderr (the journal under systemd), one line each.
int runDaemon(const DaemonConfig& config);

// goniod's command line: `goniod [--config FILE]`, `goniod --check-config FILE`.
int goniodMain(int argc, char** argv);

}  // namespace gonio::daemon
