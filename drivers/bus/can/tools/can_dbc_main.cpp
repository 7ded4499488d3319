// gonio-can-dbc: prints the DBC for a CAN encoder configuration, so a rig
// with its own base id, stride or id width gets a DBC that matches goniod.
//   gonio-can-dbc [--base-id 0x120] [--stride 0x10] [--axes 4] [--extended]
//                 [--period-ms 0] [--no-rate] [--no-time] [--no-commands]
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "gonio/bus/can/encoder.h"

int main(int argc, char** argv) {
  using gonio::bus::can::CanEncoderConfig;
  CanEncoderConfig c;
  c.axis_count = 4;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> long {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "gonio-can-dbc: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      char* end = nullptr;
      const long v = std::strtol(argv[++i], &end, 0);
      if (*end != '\0') {
        std::fprintf(stderr, "gonio-can-dbc: %s: '%s' is not a number\n", a.c_str(), argv[i]);
        std::exit(2);
      }
      return v;
    };
    if (a == "--base-id")
      c.base_id = static_cast<std::uint32_t>(value());
    else if (a == "--stride")
      c.axis_stride = static_cast<std::uint32_t>(value());
    else if (a == "--axes")
      c.axis_count = static_cast<int>(value());
    else if (a == "--period-ms")
      c.publish_period_ms = static_cast<int>(value());
    else if (a == "--extended")
      c.extended_ids = true;
    else if (a == "--no-rate")
      c.send_rate_frame = false;
    else if (a == "--no-time")
      c.send_time_frame = false;
    else if (a == "--no-commands")
      c.commands_enabled = false;
    else {
      std::fprintf(
          stderr,
          "usage: gonio-can-dbc [--base-id N] [--stride N] [--axes N] [--extended]\n"
          "                     [--period-ms N] [--no-rate] [--no-time] [--no-commands]\n");
      return a == "--help" || a == "-h" ? 0 : 2;
    }
  }
  const std::string err = c.validate();
  if (!err.empty()) {
    std::fprintf(stderr, "gonio-can-dbc: %s\n", err.c_str());
    return 2;
  }
  std::fputs(gonio::bus::can::makeDbc(c).c_str(), stdout);
  return 0;
}
