// The pieces the `gonio` subcommands share (command.h).
#include "command.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "gonio/io/atomic_file.h"

namespace gonio::cli {

namespace fs = std::filesystem;

Console::Console(bool quiet) : quiet_(quiet), tty_(::isatty(2) == 1) {}

void Console::progress(const std::string& verb, int i, int n, const std::string& item) {
  if (quiet_) return;
  if (tty_) {
    std::fprintf(stderr, "\r%s %d/%d %s\033[K", verb.c_str(), i, n, item.c_str());
    open_ = true;
    if (i == n) finish();
  } else {
    std::fprintf(stderr, "%s %d/%d %s\n", verb.c_str(), i, n, item.c_str());
  }
}

void Console::info(const std::string& msg) {
  if (quiet_) return;
  finish();
  std::fprintf(stderr, "%s\n", msg.c_str());
}

void Console::warn(const std::string& msg) {
  finish();
  std::fprintf(stderr, "gonio: warning: %s\n", msg.c_str());
}

void Console::error(const std::string& msg) {
  finish();
  std::string line = msg;
  for (char& c : line)
    if (c == '\n' || c == '\r') c = ' ';
  std::fprintf(stderr, "gonio: error: %s\n", line.c_str());
}

void Console::status(const std::string& line) {
  if (quiet_) return;
  if (tty_) {
    std::fprintf(stderr, "\r%s\033[K", line.c_str());
    open_ = true;
  } else {
    std::fprintf(stderr, "%s\n", line.c_str());
  }
}

void Console::finish() {
  if (open_) std::fputc('\n', stderr);
  open_ = false;
}

std::optional<Failure> checkSource(const FrameSource& s) {
  if (s.images.empty() && s.points.empty()) return usage("give --images DIR or --points P.csv");
  if (!s.images.empty() && !s.points.empty())
    return usage("give either --images or --points, not both");
  return std::nullopt;
}

std::optional<Failure> checkOutput(const std::string& out, const std::vector<std::string>& inputs) {
  if (out.empty()) return usage("--out: names no file (an empty path)");
  if (auto st = io::checkOutputPath(out, inputs); !st) return input("--out " + st.error());
  return std::nullopt;
}

std::optional<Failure> parseSize(const std::string& s, int* w, int* h) {
  int a = 0, b = 0;
  char x = 0, extra = 0;
  if (std::sscanf(s.c_str(), "%d%c%d%c", &a, &x, &b, &extra) != 3 || (x != 'x' && x != 'X') ||
      a <= 0 || b <= 0)
    return usage("--image-size / --size: expected WIDTHxHEIGHT in pixels (e.g. 640x480), got '" +
                 s + "'");
  *w = a;
  *h = b;
  return std::nullopt;
}

std::optional<Failure> parseLoss(const std::string& name, double scale,
                                 vision::RobustLossOptions* loss) {
  const auto t = vision::parseRobustLossType(name);
  if (!t) return usage("--loss: unknown loss '" + name + "' (none, huber, cauchy, welsch)");
  if (!(scale > 0) || !std::isfinite(scale))
    return usage("--loss-scale: must be a positive number of pixels");
  loss->type = *t;
  loss->scale_px = scale;
  return std::nullopt;
}

void addSource(CLI::App* c, FrameSource* src, const char* images_help) {
  auto* i = c->add_option("--images", src->images, images_help);
  auto* p = c->add_option("--points", src->points, "points CSV (frame,u,v,id) instead of images");
  i->excludes(p);
  c->add_option("--max-image-mpx", src->max_image_mpx,
                "refuse images above this many megapixels, from their header, before decoding "
                "(bounds the memory an image may take)")
      ->capture_default_str()
      ->check(CLI::Range(0.01, 1000.0));
}

void addQuiet(CLI::App* c, bool* quiet) {
  c->add_flag("-q,--quiet", *quiet, "no progress lines on stderr (warnings and errors stay)");
}

}  // namespace gonio::cli
