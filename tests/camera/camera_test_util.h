// Helpers for the camera tests: a temporary folder, and a small fast scene.
#pragma once

#include <gtest/gtest.h>
#include <stdlib.h>

#include <chrono>
#include <filesystem>
#include <string>

#include "gonio/camera/camera_config.h"
#include "synthetic.h"

namespace gonio::test {

// A fresh folder under the build tree, removed with the object.
class TempDir {
 public:
  TempDir() {
    std::string tmpl = std::string(GONIO_BINARY_DIR) + "/tmp-camera-XXXXXX";
    if (mkdtemp(tmpl.data()) == nullptr) ADD_FAILURE() << "mkdtemp failed";
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

inline double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The in-plane scene (whole turn visible) at half size with cheap rendering
// (no supersampling), so a frame renders in a few ms.
inline camera::CameraConfig syntheticConfig(bool cheap = true) {
  camera::CameraConfig c;
  c.id = "synth";
  c.backend = "synthetic";
  const Scene s = inPlaneScene();
  auto& syn = c.synthetic;
  syn.camera = s.truth.camera;
  syn.target = s.truth.target;
  syn.axis = s.truth.axis;
  if (cheap) {
    syn.camera.width /= 2;
    syn.camera.height /= 2;
    syn.camera.fx /= 2;
    syn.camera.fy /= 2;
    syn.camera.cx /= 2;
    syn.camera.cy /= 2;
    syn.render.supersample = 1;
  }
  return c;
}

}  // namespace gonio::test
