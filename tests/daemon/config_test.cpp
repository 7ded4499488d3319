#include "gonio/daemon/config.h"

#include <gtest/gtest.h>

#include "temp_dir.h"

using gonio::daemon::AxisConfig;
using gonio::daemon::DaemonConfig;
using gonio::daemon::loadConfig;
using gonio::test::TempDir;
using gonio::test::writeText;

namespace {

AxisConfig goodAxis(const std::string& name) {
  AxisConfig a;
  a.name = name;
  a.calibration_path = "/calibrations/" + name + ".yaml";
  a.camera.backend = "folder";
  a.camera.path = "/images/" + name;
  return a;
}

DaemonConfig goodConfig() {
  DaemonConfig c;
  c.axes = {goodAxis("rudder"), goodAxis("flap")};
  c.can.encoder.axis_count = 2;
  c.modbus.server.num_axes = 2;
  return c;
}

void expectProblem(const gonio::io::Status& s, const std::string& key, const std::string& value) {
  ASSERT_FALSE(s.ok()) << "accepted; expected a problem with " << key;
  EXPECT_EQ(s.error().rfind(key + ": ", 0), 0u) << "does not start with the key: " << s.error();
  EXPECT_NE(s.error().find(value), std::string::npos)
      << "does not name " << value << ": " << s.error();
}

}  // namespace

TEST(ConfigValidate, AGoodConfigPasses) {
  const DaemonConfig c = goodConfig();
  EXPECT_TRUE(c.validate().ok()) << c.validate().error();
  EXPECT_TRUE(c.problems().empty());
}

TEST(ConfigValidate, AxisProblemsNameTheKeyAndTheValue) {
  AxisConfig a = goodAxis("rudder");
  a.name = "Rudder Left";
  expectProblem(a.validate(), "name", "'Rudder Left'");
  a = goodAxis("rudder");
  a.direction = 2;
  expectProblem(a.validate(), "direction", "not 2");
  a = goodAxis("rudder");
  a.mismatch_alarm_frames = 0;
  expectProblem(a.validate(), "mismatch_alarm_frames", "not 0");
  a = goodAxis("rudder");
  a.calibration_path.clear();
  expectProblem(a.validate(), "calibration", "is required");
  a = goodAxis("rudder");
  a.camera.fps = -5;
  expectProblem(a.validate(), "camera", "-5");
  a = goodAxis("rudder");
  a.camera.backend = "synthetic";
  expectProblem(a.validate(), "camera.synthetic.scene", "is required");
}

TEST(ConfigValidate, DaemonProblemsNameTheFullKey) {
  DaemonConfig c = goodConfig();
  c.stale_timeout_ms = 2;
  expectProblem(c.validate(), "stale_timeout_ms", "not 2");
  c = goodConfig();
  c.axes[1].direction = 0;
  expectProblem(c.validate(), "axes[1].direction", "not 0");
  c = goodConfig();
  c.axes[1].name = "rudder";
  expectProblem(c.validate(), "axes[1].name", "'rudder' is used by another axis");
  c = goodConfig();
  c.axes.clear();
  expectProblem(c.validate(), "axes", "at least one axis");
  c = goodConfig();
  c.can.transport = "carrier-pigeon";
  expectProblem(c.validate(), "outputs.can.transport", "'carrier-pigeon'");
  c = goodConfig();
  c.modbus.server.tcp_port = 99999;
  expectProblem(c.validate(), "outputs.modbus", "port");
  c.modbus.enabled = false;  // a disabled output is not checked
  EXPECT_TRUE(c.validate().ok()) << c.validate().error();
}

TEST(ConfigValidate, ProblemsListsOnePerSectionInFileOrder) {
  DaemonConfig c = goodConfig();
  c.stale_timeout_ms = 70000;
  c.axes[0].direction = 3;
  c.axes[0].name = "BAD";  // the same axis: only its first problem
  c.axes[1].mismatch_alarm_frames = 5000;
  c.can.transport = "x";
  const auto p = c.problems();
  ASSERT_EQ(p.size(), 4u);
  EXPECT_EQ(p[0].rfind("stale_timeout_ms: ", 0), 0u) << p[0];
  EXPECT_EQ(p[1].rfind("axes[0].name: ", 0), 0u) << p[1];
  EXPECT_EQ(p[2].rfind("axes[1].mismatch_alarm_frames: ", 0), 0u) << p[2];
  EXPECT_EQ(p[3].rfind("outputs.can.transport: ", 0), 0u) << p[3];
  EXPECT_EQ(c.validate().error(), p[0]);
}

TEST(LoadConfig, MapsKeysAndDerivesWhatTheBusesNeed) {
  TempDir dir;
  const std::string path = dir / "goniod.yaml";
  writeText(path, R"(state_dir: state
stale_timeout_ms: 250
axes:
  - name: rudder
    calibration: cal/rudder.yaml
    direction: -1
    tracking: false
    camera: {backend: folder, path: frames, fps: 12}
    rate: {rate_bandwidth_hz: 4.5, max_rate_sigma_deg_s: 2}
  - name: flap
    calibration: /abs/flap.yaml
    camera: {backend: folder, path: /abs/frames}
outputs:
  can: {transport: socketcan, interface: vcan0, base_id: 0x120}
  modbus: {port: 1502}
)");
  auto c = loadConfig(path);
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c->state_dir, dir / "state");  // inputs: relative to the file
  EXPECT_EQ(c->stale_timeout_ms, 250);
  ASSERT_EQ(c->axes.size(), 2u);
  EXPECT_EQ(c->axes[0].calibration_path, dir / "cal/rudder.yaml");
  EXPECT_EQ(c->axes[0].direction, -1);
  EXPECT_FALSE(c->axes[0].tracking);
  EXPECT_EQ(c->axes[0].camera.path, dir / "frames");
  EXPECT_EQ(c->axes[0].camera.fps, 12);
  EXPECT_EQ(c->axes[0].rate.bandwidth_hz, 4.5);
  EXPECT_NEAR(c->axes[0].rate.max_rate_sigma_rad_s, 2 * M_PI / 180, 1e-12);
  EXPECT_EQ(c->axes[1].calibration_path, "/abs/flap.yaml");
  EXPECT_EQ(c->can.transport, "socketcan");
  EXPECT_EQ(c->can.encoder.base_id, 0x120u);
  EXPECT_EQ(c->can.encoder.axis_count, 2);
  EXPECT_EQ(c->modbus.server.tcp_port, 1502);
  EXPECT_EQ(c->modbus.server.num_axes, 2);
  EXPECT_EQ(c->modbus.server.stale_timeout_ms, 250);  // the default is 200
}

TEST(LoadConfig, ProblemsNameTheFileAndCountTheRest) {
  TempDir dir;
  const std::string path = dir / "goniod.yaml";
  writeText(path, R"(stale_timeout_ms: 5
typo_key: 1
axes:
  - name: rudder
    calibration: c.yaml
    direction: sideways
    camera: {backend: folder, path: f}
)");
  auto c = loadConfig(path);
  ASSERT_FALSE(c.ok());
  // Mapping problems (types, unknown keys) first, then the values.
  EXPECT_EQ(c.error().rfind(path + ": axes[0].direction: must be an integer", 0), 0u) << c.error();
  EXPECT_NE(c.error().find("and 2 more problems: typo_key: unknown key; ...)"), std::string::npos)
      << c.error();
}

TEST(LoadConfig, TheOldRateKeyIsRefusedWithItsReplacement) {
  // accel_noise_deg_s2 tuned the constant-velocity filter issue 12 replaced:
  // ignoring it would silently drop a user's tuning.
  TempDir dir;
  const std::string path = dir / "goniod.yaml";
  writeText(path, R"(axes:
  - name: rudder
    calibration: c.yaml
    camera: {backend: folder, path: f}
    rate: {accel_noise_deg_s2: 1.0}
)");
  auto c = loadConfig(path);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("axes[0].rate.accel_noise_deg_s2: no longer used"), std::string::npos)
      << c.error();
  EXPECT_NE(c.error().find("rate_bandwidth_hz"), std::string::npos) << c.error();
}
