// goniod's command line: run, or check a config and what a start needs.
#include <cstdio>
#include <string>

#include "gonio/daemon/config.h"
#include "gonio/daemon/daemon.h"

namespace gonio::daemon {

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
          "       goniod --check-config FILE  validate FILE, its calibrations and what a start\n"
          "                                   needs (folders, devices), then exit\n"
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
  if (const auto p = cfg->startProblems(); !p.empty()) {
    std::fprintf(stderr, "goniod: %s: %s%s\n", cfg->path.c_str(), p.front().c_str(),
                 p.size() > 1 ? (" (and " + std::to_string(p.size() - 1) + " more)").c_str() : "");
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
