// SocketCanTransport without a CAN bus: configuration checks and the reason
// open() gives where it cannot work (this host's kernel has no CAN). The
// behaviour on a real stack is socketcan_test.cpp, run in the VM.
#include <gtest/gtest.h>

#include "gonio/bus/can/encoder.h"
#include "gonio/bus/can/socketcan.h"

namespace gonio::bus::can {
namespace {

TEST(SocketCanConfig, DefaultsAreValid) { EXPECT_EQ(SocketCanConfig{}.validate(), ""); }

TEST(SocketCanConfig, ExplainsWhatIsWrong) {
  SocketCanConfig c;
  c.interface = "";
  EXPECT_NE(c.validate().find("interface \"\" must be 1..15 characters"), std::string::npos)
      << c.validate();
  c = {};
  c.interface = "a-very-long-interface-name";
  EXPECT_NE(c.validate().find("must be 1..15 characters"), std::string::npos);
  c = {};
  c.retry_budget_us = 100000;
  EXPECT_NE(c.validate().find("retry_budget_us is 100000, must be 0..5000"), std::string::npos);
  c = {};
  c.probe_interval_ms = 0;
  EXPECT_NE(c.validate().find("probe_interval_ms is 0"), std::string::npos);
  c = {};
  c.rx_ids = {0x800};
  EXPECT_NE(c.validate().find("receive id 2048 does not fit the id width"), std::string::npos);
  c.rx_extended = true;
  EXPECT_EQ(c.validate(), "");
}

TEST(SocketCanConfig, TakesTheEncodersCommandIds) {
  CanEncoderConfig ec;
  ec.axis_count = kMaxAxes;
  ec.base_id = 0x600;
  ASSERT_EQ(ec.validate(), "");
  SocketCanConfig c;
  c.rx_ids = CanEncoder(ec).commandIds();
  EXPECT_EQ(c.validate(), "");
}

TEST(SocketCan, OpenSaysWhyItCannot) {
  SocketCanConfig c;
  c.interface = "gonio-nosuch";
  std::string err;
  EXPECT_EQ(SocketCanTransport::open(c, &err), nullptr);
  // Without CAN in the kernel: the socket; with it: the interface.
  const bool no_can = err.find("cannot create a CAN socket") != std::string::npos &&
                      err.find("modprobe can-raw") != std::string::npos;
  const bool no_if = err.find("no such interface") != std::string::npos;
  EXPECT_TRUE(no_can || no_if) << err;
  EXPECT_EQ(err.rfind("socketcan gonio-nosuch: ", 0), 0u) << err;

  c.retry_budget_us = -1;
  EXPECT_EQ(SocketCanTransport::open(c, &err), nullptr);
  EXPECT_NE(err.find("retry_budget_us is -1"), std::string::npos) << err;
}

}  // namespace
}  // namespace gonio::bus::can
