// The keys of `--camera BACKEND[:key=value,...]` are goniod.yaml's camera keys:
// every key the spec takes is a key goniod's config reader reads (a key it did
// not read would be an "unknown key" there), at the same place.
#include <gtest/gtest.h>

#include <sstream>

#include "cli_util.h"
#include "gonio/camera/camera_spec.h"
#include "gonio/camera/factory.h"
#include "gonio/daemon/config.h"

namespace gonio::camera {
namespace {

// `a.b.c` as the YAML flow mapping {a: {b: {c: 1}}}.
std::string nested(const std::string& path) {
  std::string open, close;
  std::istringstream parts(path);
  for (std::string p; std::getline(parts, p, '.');) {
    open += "{" + p + ": ";
    close += "}";
  }
  return open + "1" + close;
}

// goniod's config with the camera block {backend: BACKEND, <the key's path>: 1}:
// its error ("" when it loads).
std::string configError(const test::TempDir& d, const std::string& backend,
                        const std::string& yaml_path) {
  const std::string body = nested(yaml_path);
  const std::string camera = "{backend: " + backend + ", " + body.substr(1, body.size() - 2) + "}";
  test::spit(d / "goniod.yaml",
             "axes:\n  - name: a\n    calibration: c.yaml\n    camera: " + camera + "\n");
  auto c = daemon::loadConfig(d / "goniod.yaml");
  return c.ok() ? std::string() : c.error();
}

TEST(CameraSpecKeys, EverySpecKeyIsReadByGoniodsConfigAtTheSamePlace) {
  test::TempDir d;
  // the check can tell: a key goniod does not read is refused by name
  EXPECT_CONTAINS(configError(d, "aravis", "aravis.no_such_key"),
                  "axes[0].camera.aravis.no_such_key: unknown key");
  int checked = 0;
  for (const auto& backend : cameraBackends()) {
    for (const auto& key : cameraSpecKeys(backend)) {
      const std::string e = configError(d, backend, key.yaml_path);
      EXPECT_EQ(e.find("unknown key"), std::string::npos)
          << backend << " spec key '" << key.key << "' is camera." << key.yaml_path
          << " in goniod.yaml, which goniod does not read: " << e;
      ++checked;
    }
  }
  EXPECT_GT(checked, 40);
}

}  // namespace
}  // namespace gonio::camera
