// What the `gonio` subcommands share (private to cli/src): the stderr
// console, failures with their exit code, the frame source and the checks of
// common arguments, and the registration function of each command group
// (cmd_*.cpp), which adds its subcommands to the app and returns how to run
// them, so runGonio only builds the app and dispatches.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "gonio/cli/cli.h"
#include "gonio/io/image_folder.h"
#include "gonio/vision/robust_loss.h"

#ifndef GONIO_VERSION
#define GONIO_VERSION "unknown"
#endif

namespace gonio::cli {

// stderr: progress (one line per item, or one \r-updated line on a tty),
// warnings and the error line.
class Console {
 public:
  explicit Console(bool quiet);
  ~Console() { finish(); }
  void progress(const std::string& verb, int i, int n, const std::string& item);
  // Informational lines (silenced by --quiet like progress).
  void info(const std::string& msg);
  void warn(const std::string& msg);
  void error(const std::string& msg);
  // A live status line: rewritten in place on a terminal, else one line each
  // call (silenced by --quiet).
  void status(const std::string& line);
  void finish();
  bool tty() const { return tty_; }

 private:
  bool quiet_;
  bool tty_;
  bool open_ = false;
};

// A failure with its exit code.
struct Failure {
  int code;
  std::string message;
};
inline Failure usage(std::string m) { return {kExitUsage, std::move(m)}; }
inline Failure input(std::string m) { return {kExitInput, std::move(m)}; }

// Frames come from a folder of images or from a points CSV, never both.
struct FrameSource {
  std::string images;
  std::string points;
  double max_image_mpx = io::kDefaultMaxImagePixels / 1e6;  // --max-image-mpx
  io::ImageLimits limits(int width = 0, int height = 0, const std::string& size_of = {}) const {
    return {static_cast<long long>(max_image_mpx * 1e6), width, height, size_of};
  }
  std::string name() const { return images.empty() ? points : images; }
};

std::optional<Failure> checkSource(const FrameSource& s);
// Before any long work: the output's folder exists and is writable, and the
// output is none of `inputs` (links followed), so no input is overwritten.
std::optional<Failure> checkOutput(const std::string& out, const std::vector<std::string>& inputs);
std::optional<Failure> parseSize(const std::string& s, int* w, int* h);
std::optional<Failure> parseLoss(const std::string& name, double scale,
                                 vision::RobustLossOptions* loss);
void addSource(CLI::App* c, FrameSource* src, const char* images_help);
// `-q,--quiet` on subcommand `c`, setting `*quiet`.
void addQuiet(CLI::App* c, bool* quiet);

// A registered subcommand: run when its app was parsed.
struct Command {
  CLI::App* app;
  std::function<std::optional<Failure>(Console&)> run;
};

// The command groups, in the order of `gonio --help`.
std::vector<Command> addCalibrateCommands(CLI::App& app, bool* quiet);  // cmd_calibrate.cpp
Command addMeasureCommand(CLI::App& app, bool* quiet);                  // cmd_measure.cpp
Command addDiffCommand(CLI::App& app);                                  // cmd_diff.cpp
Command addSimulateCommand(CLI::App& app, bool* quiet);                 // cmd_simulate.cpp
Command addReportCommand(CLI::App& app);                                // cmd_simulate.cpp
Command addCamerasCommand(CLI::App& app);                               // cmd_cameras.cpp
Command addCaptureCommand(CLI::App& app, bool* quiet);                  // cmd_capture.cpp

// "camera backends: synthetic folder ... (libcamera: not built)", for --version.
std::string cameraBackendsLine();  // cmd_cameras.cpp

}  // namespace gonio::cli
