#include "gonio/daemon/command_dispatch.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

using gonio::daemon::AxisState;
using gonio::daemon::Command;
using gonio::daemon::CommandDispatcher;
using gonio::daemon::commandFromCan;
using gonio::daemon::commandFromModbus;

namespace {

constexpr double kNoAngle = std::numeric_limits<double>::quiet_NaN();

// Two axes whose raw angles the test sets.
struct TwoAxes {
  double raw[2] = {kNoAngle, kNoAngle};
  CommandDispatcher d{{"rudder", "flap"}, [this](int axis) { return raw[axis]; }};
};

// What an axis publishes for `raw` under state `s` (AxisRunner's rule).
double output(const AxisState& s, double raw) { return s.direction * (raw - s.tare_deg); }

}  // namespace

TEST(CommandDispatch, TareHereMakesTheCurrentAngleReadTheReference) {
  for (int direction : {1, -1}) {
    TwoAxes t;
    t.raw[1] = 30.0;
    AxisState start;
    start.direction = direction;
    t.d.setState(1, start);
    auto r = t.d.dispatch(Command::tareHere(1, 10.0));
    ASSERT_TRUE(r.ok()) << r.error();
    EXPECT_EQ(r->axis, 1);
    EXPECT_DOUBLE_EQ(output(r->state, 30.0), 10.0);
    EXPECT_DOUBLE_EQ(r->state.tare_deg, direction > 0 ? 20.0 : 40.0);
    EXPECT_EQ(t.d.state(1), r->state);
    EXPECT_EQ(t.d.state(0), AxisState{});  // the other axis is untouched
    EXPECT_NE(r->reply.find("axis flap"), std::string::npos) << r->reply;
  }
}

TEST(CommandDispatch, TareBeforeAnyAngleIsRefusedAndChangesNothing) {
  TwoAxes t;
  AxisState s;
  s.tare_deg = 3;
  t.d.setState(0, s);
  auto r = t.d.dispatch(Command::tareHere(0, 0.0));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error(), "axis rudder: tare refused: no angle measured yet");
  EXPECT_EQ(t.d.state(0), s);
}

TEST(CommandDispatch, UnknownAxesAreRefused) {
  TwoAxes t;
  t.raw[0] = t.raw[1] = 5;
  for (int axis : {-1, 2, 15}) {
    auto r = t.d.dispatch(Command::setEnabled(axis, false));
    ASSERT_FALSE(r.ok()) << axis;
    EXPECT_NE(r.error().find("axis " + std::to_string(axis)), std::string::npos) << r.error();
    EXPECT_NE(r.error().find("0..1"), std::string::npos) << r.error();
  }
  EXPECT_EQ(t.d.state(0), AxisState{});
  EXPECT_EQ(t.d.state(1), AxisState{});
}

TEST(CommandDispatch, ZeroOffsetDirectionAndEnableGoToTheirAxis) {
  TwoAxes t;
  auto r = t.d.dispatch(Command::setTareOffset(0, -7.25));
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(t.d.state(0).tare_deg, -7.25);
  r = t.d.dispatch(Command::setDirection(1, -5));  // the sign counts
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(t.d.state(1).direction, -1);
  EXPECT_EQ(t.d.state(0).direction, 1);
  r = t.d.dispatch(Command::setDirection(1, 0));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(t.d.state(1).direction, 1);
  r = t.d.dispatch(Command::setEnabled(1, false));
  ASSERT_TRUE(r.ok());
  EXPECT_FALSE(t.d.state(1).enabled);
  EXPECT_TRUE(t.d.state(0).enabled);
  EXPECT_EQ(r->reply, "axis flap: tare 0.000000 deg, direction 1, disabled");
  EXPECT_EQ(t.d.state(0).tare_deg, -7.25);  // earlier changes stay
}

TEST(CommandDispatch, ACombinedCommandTaresWithTheNewDirection) {
  TwoAxes t;
  t.raw[0] = 100.0;
  Command c;
  c.axis = 0;
  c.direction = -1;
  c.reference_deg = 25.0;
  c.enabled = false;
  auto r = t.d.dispatch(c);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->state.direction, -1);
  EXPECT_DOUBLE_EQ(output(r->state, 100.0), 25.0);
  EXPECT_FALSE(r->state.enabled);
}

TEST(CommandDispatch, CanCommandsMapToTheirChanges) {
  using Code = gonio::bus::can::CanCommand::Code;
  gonio::bus::can::CanCommand can;
  can.axis = 1;
  can.code = Code::kTare;
  can.reference_deg = -4.5;
  auto c = commandFromCan(can);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->axis, 1);
  EXPECT_EQ(c->reference_deg, -4.5);
  EXPECT_FALSE(c->tare_offset_deg || c->direction || c->enabled);

  can.code = Code::kClearTare;
  c = commandFromCan(can);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->tare_offset_deg, 0.0);
  EXPECT_FALSE(c->reference_deg);

  can.code = Code::kEnable;
  EXPECT_EQ(commandFromCan(can)->enabled, true);
  can.code = Code::kDisable;
  EXPECT_EQ(commandFromCan(can)->enabled, false);
}

TEST(CommandDispatch, ModbusCommandsMapToTheirChanges) {
  using K = gonio::bus::modbus::CommandKind;
  gonio::bus::modbus::ModbusCommand mb;
  mb.axis = 0;
  mb.kind = K::kTare;
  auto c = commandFromModbus(mb);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->reference_deg, 0.0);  // zero here

  mb.kind = K::kSetTareOffset;
  mb.value = 12.5;
  EXPECT_EQ(commandFromModbus(mb)->tare_offset_deg, 12.5);
  mb.kind = K::kSetDirection;
  mb.value = -1;
  EXPECT_EQ(commandFromModbus(mb)->direction, -1);
  mb.kind = K::kSetEnabled;
  mb.value = 0;
  EXPECT_EQ(commandFromModbus(mb)->enabled, false);
  mb.value = 1;
  EXPECT_EQ(commandFromModbus(mb)->enabled, true);
}
