#include "gonio/daemon/staleness.h"

#include <gtest/gtest.h>

using gonio::daemon::staleMeasurement;
using gonio::daemon::StalenessTracker;
using Verdict = StalenessTracker::Verdict;

namespace {

constexpr std::int64_t kMs = 1'000'000;

}  // namespace

TEST(Staleness, AnAxisThatNeverMeasuresGoesStaleAfterTheTimeout) {
  StalenessTracker t(150 * kMs);
  t.start(1000 * kMs);  // the clock need not start at 0
  EXPECT_EQ(t.check(1000 * kMs), Verdict::kFresh);
  EXPECT_EQ(t.check(1150 * kMs), Verdict::kFresh);  // exactly the timeout: not yet
  EXPECT_FALSE(t.stale());
  EXPECT_EQ(t.check(1150 * kMs + 1), Verdict::kBecameStale);
  EXPECT_TRUE(t.stale());
}

TEST(Staleness, StaleIsRepeatedEveryIntervalAndQuietBetween) {
  StalenessTracker t(100 * kMs, 50 * kMs);
  t.start(0);
  ASSERT_EQ(t.check(101 * kMs), Verdict::kBecameStale);
  EXPECT_EQ(t.check(111 * kMs), Verdict::kQuiet);
  EXPECT_EQ(t.check(151 * kMs), Verdict::kQuiet);  // 50 ms exactly: not yet
  EXPECT_EQ(t.check(152 * kMs), Verdict::kStillStale);
  EXPECT_EQ(t.check(160 * kMs), Verdict::kQuiet);
  EXPECT_EQ(t.check(203 * kMs), Verdict::kStillStale);
  EXPECT_TRUE(t.stale());
}

TEST(Staleness, OnlyValidMeasurementsKeepAnAxisFresh) {
  StalenessTracker t(150 * kMs);
  t.start(0);
  EXPECT_FALSE(t.onMeasurement(false, 140 * kMs));  // invalid: does not count
  EXPECT_EQ(t.check(151 * kMs), Verdict::kBecameStale);
  EXPECT_TRUE(t.onMeasurement(true, 160 * kMs));  // ends the stale spell
  EXPECT_FALSE(t.stale());
  EXPECT_EQ(t.check(200 * kMs), Verdict::kFresh);
  EXPECT_FALSE(t.onMeasurement(true, 210 * kMs));  // fresh already: nothing to say
  // Freshness counts from the capture time of the last valid frame.
  EXPECT_EQ(t.check(360 * kMs), Verdict::kFresh);
  EXPECT_EQ(t.check(360 * kMs + 1), Verdict::kBecameStale);
}

TEST(Staleness, StaleMessageKeepsIdentityDropsOkAndNamesTheCauses) {
  gonio::bus::Measurement last;
  last.axis = 1;
  last.sequence = 41;
  last.counter = 17;
  last.t_capture_mono_ns = 5 * kMs;
  last.t_capture_wall_ns = 123456789;
  last.valid = true;
  last.angle_deg = 12.5;
  last.status = gonio::bus::kStatusOk | gonio::bus::kStatusCalibrationMismatch;

  const auto m = staleMeasurement(last, 1, 300 * kMs, true, true);
  EXPECT_EQ(m.axis, 1);
  EXPECT_EQ(m.sequence, 41u);
  EXPECT_EQ(m.counter, 17u);
  EXPECT_EQ(m.t_capture_mono_ns, 5 * kMs);
  EXPECT_EQ(m.t_capture_wall_ns, 123456789);
  EXPECT_EQ(m.t_result_mono_ns, 300 * kMs);
  EXPECT_FALSE(m.valid);
  EXPECT_EQ(m.status, gonio::bus::kStatusStale | gonio::bus::kStatusCalibrationMismatch);

  const auto faulty = staleMeasurement(last, 1, 300 * kMs, false, false);
  EXPECT_EQ(faulty.status, gonio::bus::kStatusStale | gonio::bus::kStatusCalibrationMismatch |
                               gonio::bus::kStatusCameraFault |
                               gonio::bus::kStatusCalibrationMissing);
}
