// Fault injection: a stall (honest timeouts, then frames again), an end after
// N frames, an error after N frames.
#include <gtest/gtest.h>

#include <algorithm>
#include <sstream>

#include "camera_test_util.h"
#include "gonio/camera/factory.h"

using namespace gonio::camera;
using gonio::test::secondsSince;
using std::chrono::milliseconds;

namespace {

// A cheap source: a ring of two small renders.
CameraConfig ringConfig() {
  CameraConfig c = gonio::test::syntheticConfig();
  c.synthetic.mode = "ring";
  c.synthetic.ring_frames = 2;
  c.fps = 100;
  return c;
}

struct Call {
  FrameStatus status;
  double at_s;    // frames: capture time since the first frame's; timeouts: return time
  double took_s;  // how long next() waited
};

std::vector<Call> run(Camera& cam, double for_s, milliseconds timeout) {
  std::vector<Call> calls;
  Frame f;
  EXPECT_EQ(cam.next(&f, milliseconds(1000)), FrameStatus::kOk);
  const std::int64_t first_ns = f.t_capture_mono_ns;
  // steady_clock is CLOCK_MONOTONIC: both times share the first frame's origin
  const auto t0 = std::chrono::steady_clock::time_point(std::chrono::nanoseconds(first_ns));
  while (secondsSince(t0) < for_s) {
    const auto t = std::chrono::steady_clock::now();
    const FrameStatus s = cam.next(&f, timeout);
    const double took = secondsSince(t);
    const double at_s =
        s == FrameStatus::kOk ? (f.t_capture_mono_ns - first_ns) * 1e-9 : secondsSince(t0);
    calls.push_back({s, at_s, took});
  }
  return calls;
}

// Empty if the calls show the stall [begin_s, end_s) honestly, otherwise what
// was wrong.
std::string checkStall(const std::vector<Call>& calls, double begin_s, double end_s,
                       double timeout_s) {
  std::ostringstream why;
  int timeouts = 0;
  std::vector<double> took;
  double last_before = -1, first_after = 1e9;
  for (const Call& c : calls) {
    if (c.status == FrameStatus::kTimeout) {
      ++timeouts;
      took.push_back(c.took_s);
      if (c.took_s < timeout_s - 0.001) why << "a timeout returned early, at " << c.at_s << "; ";
      if (c.took_s > timeout_s + 0.100) why << "a timeout took " << c.took_s << " s; ";
      if (c.at_s < begin_s - 0.03 || c.at_s > end_s + 0.03)
        why << "a timeout outside the stall, at " << c.at_s << "; ";
    } else if (c.status == FrameStatus::kOk) {
      if (c.at_s < (begin_s + end_s) / 2)
        last_before = std::max(last_before, c.at_s);
      else
        first_after = std::min(first_after, c.at_s);
      // (times count from the first frame, a few ms after start() under load)
      if (c.at_s > begin_s + 0.01 && c.at_s < end_s - 0.01)
        why << "a frame captured during the stall, at " << c.at_s << "; ";
    } else {
      why << "status " << static_cast<int>(c.status) << "; ";
    }
  }
  if (timeouts < static_cast<int>((end_s - begin_s) / timeout_s) - 2)
    why << "only " << timeouts << " timeouts; ";
  // Wake-ups are late on a loaded machine; most are on time.
  std::sort(took.begin(), took.end());
  if (!took.empty() && took[took.size() / 2] > timeout_s + 0.005)
    why << "median timeout took " << took[took.size() / 2] << " s; ";
  if (std::abs(last_before - begin_s) > 0.03) why << "last frame before at " << last_before << "; ";
  if (std::abs(first_after - end_s) > 0.03) why << "first frame after at " << first_after << "; ";
  return why.str();
}

// A loaded machine (other builds, a VM) can starve one run of its wake-ups; a
// wrong stall fails every run.
void expectStall(const CameraConfig& c, double run_s, milliseconds timeout) {
  std::string why;
  for (int attempt = 0; attempt < 3; ++attempt) {
    auto cam = makeCamera(c);
    ASSERT_TRUE(cam->start()) << cam->error();
    why = checkStall(run(*cam, run_s, timeout), *c.faults.stall_at_s,
                     *c.faults.stall_at_s + c.faults.stall_for_s, timeout.count() * 1e-3);
    if (why.empty()) {
      if (!c.as_fast_as_possible) {
        // the stall's frame times are missed, not queued
        EXPECT_GE(cam->stats().frames_missed, c.faults.stall_for_s * c.fps - 2);
      }
      break;
    }
    std::printf("stall run %d: %s\n", attempt, why.c_str());
  }
  EXPECT_EQ(why, "");
}

}  // namespace

TEST(FaultInjection, PacedStallTimesOutHonestlyThenResumes) {
  CameraConfig c = ringConfig();
  c.faults.stall_at_s = 0.2;
  c.faults.stall_for_s = 0.3;
  expectStall(c, 0.7, milliseconds(40));
}

TEST(FaultInjection, StallAlsoHoldsAnAsFastAsPossibleSource) {
  CameraConfig c = ringConfig();
  c.as_fast_as_possible = true;
  c.faults.stall_at_s = 0.1;
  c.faults.stall_for_s = 0.2;
  // Frames flow with no pause before and after; the buffered ones drain at 0.1 s.
  expectStall(c, 0.4, milliseconds(25));
}

TEST(FaultInjection, EndAfterNFrames) {
  CameraConfig c = ringConfig();
  c.as_fast_as_possible = true;
  c.faults.end_after_frames = 5;
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start());
  Frame f;
  for (int i = 0; i < 5; ++i) ASSERT_EQ(cam->next(&f, milliseconds(1000)), FrameStatus::kOk);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(cam->next(&f, milliseconds(1000)), FrameStatus::kEnd);
  EXPECT_EQ(cam->next(&f, milliseconds(1000)), FrameStatus::kEnd);
  EXPECT_LT(secondsSince(t0), 0.05);  // at once, not after the timeout
  EXPECT_EQ(cam->stats().frames_delivered, 5u);
}

TEST(FaultInjection, ErrorAfterNFrames) {
  CameraConfig c = ringConfig();
  c.id = "rudder";
  c.faults.error_after_frames = 3;
  auto cam = makeCamera(c);
  ASSERT_TRUE(cam->start());
  Frame f;
  for (int i = 0; i < 3; ++i) ASSERT_EQ(cam->next(&f, milliseconds(1000)), FrameStatus::kOk);
  EXPECT_EQ(cam->next(&f, milliseconds(1000)), FrameStatus::kError);
  EXPECT_EQ(cam->error(), "camera rudder: injected fault: error after 3 frames");
  EXPECT_EQ(cam->next(&f, milliseconds(10)), FrameStatus::kError);
  // a restart clears the fault
  ASSERT_TRUE(cam->start());
  EXPECT_EQ(cam->next(&f, milliseconds(1000)), FrameStatus::kOk);
  EXPECT_EQ(cam->error(), "");
}
