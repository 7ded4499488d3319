// CameraConfig / Trajectory validation and the trajectory formulas.
#include <gtest/gtest.h>

#include <cmath>

#include "camera_test_util.h"
#include "gonio/camera/factory.h"

using namespace gonio::camera;

TEST(CameraConfig, SyntheticSceneIsValid) {
  EXPECT_EQ(gonio::test::syntheticConfig().validate(), "");
}

TEST(CameraConfig, DefaultSyntheticWithoutSceneSaysSo) {
  const std::string w = CameraConfig{}.validate();
  EXPECT_NE(w.find("image size must be positive"), std::string::npos) << w;
}

TEST(CameraConfig, UnknownBackendIsNamed) {
  CameraConfig c;
  c.backend = "webcam";
  EXPECT_NE(c.validate().find("backend 'webcam' is not one of folder, video, synthetic"),
            std::string::npos);
}

TEST(CameraConfig, FolderNeedsPathAndPositiveFps) {
  CameraConfig c;
  c.backend = "folder";
  c.fps = 0;
  const std::string w = c.validate();
  EXPECT_NE(w.find("needs a path"), std::string::npos) << w;
  EXPECT_NE(w.find("fps must be above 0"), std::string::npos) << w;
  c.as_fast_as_possible = true;  // fps ignored then
  c.path = "/x";
  EXPECT_EQ(c.validate(), "");
}

TEST(CameraConfig, BufferAndFaultBounds) {
  CameraConfig c = gonio::test::syntheticConfig();
  c.buffer_frames = 0;
  c.faults.stall_at_s = 1.0;
  c.faults.stall_for_s = 0;
  const std::string w = c.validate();
  EXPECT_NE(w.find("buffer_frames must be 1 to 64"), std::string::npos) << w;
  EXPECT_NE(w.find("stall_for_s must be above 0"), std::string::npos) << w;
}

TEST(CameraConfig, RingMemoryIsBounded) {
  CameraConfig c = gonio::test::syntheticConfig(false);
  c.synthetic.mode = "ring";
  c.synthetic.ring_frames = 5000;  // 5000 x 640x480 = 1.5 GB
  EXPECT_NE(c.validate().find("exceed the 1 GiB bound"), std::string::npos) << c.validate();
  c.synthetic.mode = "wobble";
  EXPECT_NE(c.validate().find("mode 'wobble' is not one of exact, grid, ring"), std::string::npos);
}

TEST(CameraConfig, FactoryRefusesInvalidConfigWithReason) {
  CameraConfig c;
  c.id = "rudder";
  c.backend = "folder";
  std::string why;
  EXPECT_EQ(makeCamera(c, &why), nullptr);
  EXPECT_NE(why.find("camera rudder: a folder camera needs a path"), std::string::npos) << why;
}

TEST(Trajectory, InvalidParametersAreNamed) {
  Trajectory t;
  t.kind = "sine";
  t.frequency_hz = 0;
  EXPECT_NE(t.validate().find("frequency_hz must be above 0"), std::string::npos);
  t.kind = "steps";
  t.step_angles_deg.clear();
  EXPECT_NE(t.validate().find("at least one angle"), std::string::npos);
  t.kind = "ramp";
  t.from_deg = t.to_deg = 3;
  EXPECT_NE(t.validate().find("from_deg and to_deg are equal"), std::string::npos);
  t.kind = "zigzag";
  EXPECT_NE(t.validate().find("'zigzag' is not one of sine, steps, ramp"), std::string::npos);
}

TEST(Trajectory, SineFollowsFormula) {
  Trajectory t;
  t.kind = "sine";
  t.amplitude_deg = 15;
  t.frequency_hz = 0.5;
  t.offset_deg = 2;
  for (double s : {-3.1, 0.0, 0.25, 0.7, 1.0, 12.345, 1.7e9 + 0.123}) {
    const double expect = 2 + 15 * std::sin(2 * M_PI * 0.5 * s);
    EXPECT_NEAR(t.angleDeg(s), expect, 1e-5) << s;
  }
  EXPECT_DOUBLE_EQ(t.periodS(), 2.0);
}

TEST(Trajectory, StepsHoldEachAngle) {
  Trajectory t;
  t.kind = "steps";
  t.step_angles_deg = {0, 10, -5};
  t.hold_s = 0.5;
  EXPECT_EQ(t.angleDeg(0.0), 0);
  EXPECT_EQ(t.angleDeg(0.49), 0);
  EXPECT_EQ(t.angleDeg(0.5), 10);
  EXPECT_EQ(t.angleDeg(1.2), -5);
  EXPECT_EQ(t.angleDeg(1.5), 0);  // cycles
  EXPECT_EQ(t.angleDeg(-0.1), -5);
  EXPECT_DOUBLE_EQ(t.periodS(), 1.5);
}

TEST(Trajectory, RampGoesThereHoldsAndComesBack) {
  Trajectory t;
  t.kind = "ramp";
  t.from_deg = -10;
  t.to_deg = 10;
  t.rate_deg_s = 20;  // 1 s each way
  t.hold_s = 0.5;
  EXPECT_NEAR(t.angleDeg(0.0), -10, 1e-12);
  EXPECT_NEAR(t.angleDeg(0.25), -5, 1e-12);
  EXPECT_NEAR(t.angleDeg(1.2), 10, 1e-12);   // holding at to_deg
  EXPECT_NEAR(t.angleDeg(2.0), 0, 1e-12);    // half way back
  EXPECT_NEAR(t.angleDeg(2.8), -10, 1e-12);  // holding at from_deg
  EXPECT_NEAR(t.angleDeg(3.25), -5, 1e-12);  // next period
  EXPECT_DOUBLE_EQ(t.periodS(), 3.0);
  t.from_deg = 10;  // downwards works the same
  t.to_deg = -10;
  EXPECT_NEAR(t.angleDeg(0.25), 5, 1e-12);
}
