// `--camera BACKEND[:key=value,...]` (gonio/camera/camera_spec.h): the keys are
// goniod.yaml's camera keys, and every mistake is named.
#include "gonio/camera/camera_spec.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "cli_util.h"
#include "gonio/camera/factory.h"

namespace gonio::camera {
namespace {

CameraSpec parsed(const std::string& text) {
  CameraSpec s;
  std::string why;
  EXPECT_TRUE(parseCameraSpec(text, &s, &why)) << text << ": " << why;
  return s;
}

std::string refused(const std::string& text) {
  CameraSpec s;
  std::string why;
  EXPECT_FALSE(parseCameraSpec(text, &s, &why)) << text;
  return why;
}

TEST(CameraSpec, AravisKeysAreTheYamlKeysOfItsSection) {
  const CameraSpec s = parsed(
      "aravis:device=127.0.0.1,pixel_format=Mono12,exposure_us=2000,gain=3.5,width=640,"
      "height=480,frame_rate=25,buffers=6,fps=12");
  EXPECT_EQ(s.config.backend, "aravis");
  EXPECT_EQ(s.config.aravis.device, "127.0.0.1");
  EXPECT_EQ(s.config.aravis.pixel_format, "Mono12");
  EXPECT_EQ(s.config.aravis.exposure_us, 2000);
  EXPECT_EQ(s.config.aravis.gain, 3.5);
  EXPECT_EQ(s.config.aravis.width, 640);
  EXPECT_EQ(s.config.aravis.height, 480);
  EXPECT_EQ(s.config.aravis.frame_rate, 25);
  EXPECT_EQ(s.config.aravis.buffers, 6);
  EXPECT_EQ(s.config.fps, 12);  // a common key: camera.fps
  // what is not given keeps goniod.yaml's default
  EXPECT_EQ(s.config.aravis.lost_after_ms, AravisConfig{}.lost_after_ms);
}

TEST(CameraSpec, EveryBackendTakesItsDeviceAndTheBareNameTakesDefaults) {
  EXPECT_EQ(parsed("v4l2:device=/dev/video7").config.v4l2.device, "/dev/video7");
  EXPECT_EQ(parsed("libcamera:device=platform/vimc.0 Sensor B").config.libcamera.device,
            "platform/vimc.0 Sensor B");
  const CameraSpec bare = parsed("v4l2");
  EXPECT_EQ(bare.config.backend, "v4l2");
  EXPECT_EQ(bare.config.v4l2.device, V4l2Config{}.device);
  EXPECT_EQ(parsed("aravis:").config.backend, "aravis");
}

TEST(CameraSpec, FileBackendsAndTheSyntheticSceneWithNestedKeysAndLists) {
  const CameraSpec f = parsed("folder:path=frames,loop=false,as_fast_as_possible=true");
  EXPECT_EQ(f.config.path, "frames");
  EXPECT_FALSE(f.config.loop);
  EXPECT_TRUE(f.config.as_fast_as_possible);
  const CameraSpec s = parsed(
      "synthetic:scene=axis.yaml,trajectory.kind=steps,trajectory.step_angles_deg=[0,12.5,-3],"
      "render.noise_grey=2,faults.end_after_frames=9");
  EXPECT_EQ(s.scene, "axis.yaml");
  EXPECT_EQ(s.config.synthetic.trajectory.kind, "steps");
  EXPECT_EQ(s.config.synthetic.trajectory.step_angles_deg, (std::vector<double>{0, 12.5, -3}));
  EXPECT_EQ(s.config.synthetic.render.noise_sigma_grey, 2);
  ASSERT_TRUE(s.config.faults.end_after_frames.has_value());
  EXPECT_EQ(*s.config.faults.end_after_frames, 9u);
}

TEST(CameraSpec, MistakesNameTheKey) {
  EXPECT_CONTAINS(refused("gige:device=1"), "camera backend 'gige' is not one of synthetic");
  const std::string unknown = refused("aravis:device=1,exposure=20");
  EXPECT_CONTAINS(unknown, "aravis: unknown key 'exposure'");
  EXPECT_CONTAINS(unknown, "exposure_us");  // the keys it does take are listed
  // another backend's key is not this one's
  EXPECT_CONTAINS(refused("v4l2:offset_x=3"), "v4l2: unknown key 'offset_x'");
  EXPECT_CONTAINS(refused("aravis:exposure_us=fast"),
                  "aravis: exposure_us must be a number (got 'fast')");
  EXPECT_CONTAINS(refused("aravis:width=64.5"), "aravis: width must be an integer (got '64.5')");
  EXPECT_CONTAINS(refused("aravis:buffers=99999999999"), "buffers must be an integer");
  EXPECT_CONTAINS(refused("folder:loop=maybe"), "folder: loop must be true or false");
  EXPECT_CONTAINS(refused("aravis:device=a,device=b"), "aravis: key 'device' given twice");
  EXPECT_CONTAINS(refused("aravis:device"), "aravis: 'device' is not key=value");
  EXPECT_CONTAINS(refused("synthetic:trajectory.step_angles_deg=[1,,2]"),
                  "trajectory.step_angles_deg must be a list of numbers");
  EXPECT_CONTAINS(refused("folder:faults.end_after_frames=-1"), "a non-negative integer");
}

TEST(CameraSpec, KeysListTheBackendsOwnThenTheCommonOnes) {
  auto names = [](const std::string& backend) {
    std::vector<std::string> n;
    for (const auto& k : cameraSpecKeys(backend)) n.push_back(k.key);
    return n;
  };
  const auto keys = cameraSpecKeys("aravis");
  ASSERT_FALSE(keys.empty());
  EXPECT_EQ(keys.front().key, "device");
  EXPECT_EQ(keys.front().yaml_path, "aravis.device");
  EXPECT_EQ(keys.front().type, "a string");
  const auto aravis = names("aravis");
  EXPECT_NE(std::find(aravis.begin(), aravis.end(), "fps"), aravis.end());
  EXPECT_EQ(std::find(aravis.begin(), aravis.end(), "scene"), aravis.end());  // synthetic's
  for (const auto& backend : cameraBackends()) {
    if (backend == "folder" || backend == "video" || backend == "synthetic") continue;
    const auto k = names(backend);
    EXPECT_NE(std::find(k.begin(), k.end(), "device"), k.end()) << backend;
  }
}

// A parsed spec is a config makeCamera takes: what a value means is
// validate()'s to say.
TEST(CameraSpec, MeaningIsLeftToValidate) {
  const CameraSpec s = parsed("aravis:device=127.0.0.1,pixel_format=RGB8");
  EXPECT_CONTAINS(s.config.validate(), "pixel_format 'RGB8'");
  EXPECT_EQ(parsed("folder:path=x").config.validate(), "");
}

}  // namespace
}  // namespace gonio::camera
