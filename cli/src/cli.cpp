// The `gonio` command line: the app (CLI11) with the subcommands of each
// command group (cmd_*.cpp), parsing, and dispatch to the one that was given.
// Each subcommand reads and validates all its input, does the work, and only
// then writes its output file atomically; any error is one line on stderr.
#include "gonio/cli/cli.h"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <optional>
#include <string>
#include <vector>

#include "command.h"

namespace gonio::cli {

namespace {

// A parse error (or a request for help or the version) as the exit code.
int parseOrExit(CLI::App& app, int argc, char** argv, bool* parsed) {
  *parsed = false;
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::string msg = e.what();
    for (char& c : msg)
      if (c == '\n') c = ' ';
    std::fprintf(stderr, "gonio: error: %s (see gonio --help)\n", msg.c_str());
    return kExitUsage;
  }
  *parsed = true;
  return kExitOk;
}

}  // namespace

int runGonio(int argc, char** argv) {
  CLI::App app{"gonio " GONIO_VERSION
               ": single-axis rotation angle from a camera and a printed checkerboard "
               "(Dong et al. 2015).\nExit codes: 0 ok, 1 bad input or failed processing, 2 usage."};
  app.option_defaults()->always_capture_default();
  app.set_version_flag(
      "--version", [] { return std::string("gonio " GONIO_VERSION "\n") + cameraBackendsLine(); },
      "print the version and the camera backends this build has");
  app.require_subcommand(1);
  bool quiet = false;

  std::vector<Command> commands = addCalibrateCommands(app, &quiet);
  commands.push_back(addMeasureCommand(app, &quiet));
  commands.push_back(addDiffCommand(app));
  commands.push_back(addSimulateCommand(app, &quiet));
  commands.push_back(addReportCommand(app));
  commands.push_back(addCamerasCommand(app));
  commands.push_back(addCaptureCommand(app, &quiet));

  bool parsed = false;
  if (const int code = parseOrExit(app, argc, argv, &parsed); !parsed) return code;

  Console console(quiet);
  std::optional<Failure> failure;
  try {
    for (const Command& c : commands)
      if (c.app->parsed()) {
        failure = c.run(console);
        break;
      }
  } catch (const std::exception& e) {
    failure = input(std::string("internal error: ") + e.what());
  }
  if (failure) {
    console.error(failure->message);
    return failure->code;
  }
  return kExitOk;
}

}  // namespace gonio::cli
