// `gonio cameras`: what each camera backend with discovery (aravis, v4l2,
// libcamera) sees, as text or JSON; and the backends line of `gonio --version`.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "camera_listing.h"
#include "command.h"

namespace gonio::cli {

namespace {

// The file backends have nothing to discover.
bool hasDiscovery(const std::string& backend) {
  return backend != "synthetic" && backend != "folder" && backend != "video";
}

BackendListing listBackend(const std::string& backend) {
  BackendListing l;
  l.backend = backend;
  l.built = camera::backendBuilt(backend);
  if (l.built) l.ok = camera::listCameras(backend, &l.cameras, &l.error);
  return l;
}

// --- text -------------------------------------------------------------------

// JSON has no NaN or infinity: a rate that is not a number is not known (0).
std::string fmtNumber(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", std::isfinite(v) ? v : 0.0);
  return b;
}

std::string rateText(const camera::CameraMode& m) {
  if (m.max_fps <= 0) return "";
  if (m.min_fps > 0 && m.min_fps != m.max_fps)
    return " " + fmtNumber(m.min_fps) + "-" + fmtNumber(m.max_fps) + " fps";
  return " " + fmtNumber(m.max_fps) + " fps";
}

std::string cameraText(const camera::CameraInfo& c) {
  std::string s = "  " + (c.device.empty() ? std::string("(no id)") : c.device) + "\n";
  if (!c.model.empty()) s += "    model   " + c.model + "\n";
  if (!c.serial.empty()) s += "    serial  " + c.serial + "\n";
  if (!c.address.empty()) s += "    address " + c.address + "\n";
  if (c.modes.empty()) s += "    modes   (not reported)\n";
  for (const auto& m : c.modes) {
    std::string size = m.width > 0 ? " " + std::to_string(m.width) + "x" + std::to_string(m.height)
                                   : std::string();
    s += "    mode    " + m.pixel_format + size + rateText(m) + "\n";
  }
  return s;
}

// --- JSON -------------------------------------------------------------------

std::string jsonString(const std::string& s) {
  std::string o = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += static_cast<char>(c);
    } else if (c < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      o += b;
    } else {
      o += static_cast<char>(c);
    }
  }
  return o + "\"";
}

std::string modeJson(const camera::CameraMode& m) {
  return "{\"pixel_format\": " + jsonString(m.pixel_format) +
         ", \"width\": " + std::to_string(m.width) + ", \"height\": " + std::to_string(m.height) +
         ", \"min_fps\": " + fmtNumber(m.min_fps) + ", \"max_fps\": " + fmtNumber(m.max_fps) + "}";
}

std::string cameraJson(const camera::CameraInfo& c) {
  std::string modes;
  for (const auto& m : c.modes) modes += (modes.empty() ? "" : ", ") + modeJson(m);
  return "{\"device\": " + jsonString(c.device) + ", \"model\": " + jsonString(c.model) +
         ", \"serial\": " + jsonString(c.serial) + ", \"address\": " + jsonString(c.address) +
         ", \"modes\": [" + modes + "]}";
}

std::string backendJson(const BackendListing& l) {
  std::string cams;
  for (const auto& c : l.cameras)
    cams += std::string(cams.empty() ? "" : ",") + "\n      " + cameraJson(c);
  return "{\"backend\": " + jsonString(l.backend) + ", \"built\": " + (l.built ? "true" : "false") +
         ", \"ok\": " + (l.ok ? "true" : "false") + ", \"error\": " + jsonString(l.error) +
         ", \"cameras\": [" + cams + (cams.empty() ? "" : "\n    ") + "]}";
}

}  // namespace

std::string listingText(const BackendListing& l) {
  if (!l.built) return l.backend + ": not built\n";
  if (!l.ok) return l.backend + ": cannot list cameras: " + l.error + "\n";
  const size_t n = l.cameras.size();
  std::string s =
      l.backend + ": " + (n == 0 ? "no cameras" : std::to_string(n) + " camera(s)") + "\n";
  for (const auto& c : l.cameras) s += cameraText(c);
  return s;
}

std::string listingJson(const std::vector<BackendListing>& all) {
  std::string out;
  for (const auto& l : all) out += std::string(out.empty() ? "" : ",") + "\n    " + backendJson(l);
  return "{\"backends\": [" + out + "\n]}\n";
}

namespace {

struct CamerasArgs {
  std::string backend;
  bool json = false;
};

std::optional<Failure> cmdCameras(const CamerasArgs& a) {
  std::vector<std::string> names;
  for (const auto& b : camera::cameraBackends())
    if (hasDiscovery(b) && (a.backend.empty() || a.backend == b)) names.push_back(b);
  if (!a.backend.empty() && names.empty()) {
    std::string known;
    for (const auto& b : camera::cameraBackends())
      if (hasDiscovery(b)) known += (known.empty() ? "" : ", ") + b;
    return usage("--backend: '" + a.backend + "' is not a backend with discovery (" + known +
                 "; the file backends have nothing to find)");
  }
  std::vector<BackendListing> all;
  for (const auto& b : names) all.push_back(listBackend(b));
  std::string out = a.json ? listingJson(all) : std::string();
  if (!a.json)
    for (const auto& l : all) out += listingText(l);
  std::fputs(out.c_str(), stdout);
  // One backend asked for by name that cannot answer is a failure; in the
  // overview a backend that is not built or fails is reported, not fatal.
  if (!a.backend.empty() && !all[0].ok)
    return input(a.backend + ": " + (all[0].built ? all[0].error : "not built in this gonio"));
  return std::nullopt;
}

}  // namespace

std::string cameraBackendsLine() {
  std::string built, missing;
  for (const auto& b : camera::cameraBackends()) {
    if (camera::backendBuilt(b))
      built += " " + b;
    else
      missing += " (" + b + ": not built)";
  }
  return "camera backends:" + built + missing;
}

Command addCamerasCommand(CLI::App& app) {
  auto a = std::make_shared<CamerasArgs>();
  auto* c = app.add_subcommand(
      "cameras", "list the cameras each backend with discovery sees (aravis, v4l2, libcamera)");
  c->add_option("--backend", a->backend, "only this backend");
  c->add_flag("--json", a->json, "JSON on stdout (for scripts)");
  return {c, [a](Console&) { return cmdCameras(*a); }};
}

}  // namespace gonio::cli
