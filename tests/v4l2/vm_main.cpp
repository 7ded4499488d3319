// main of v4l2_vm_test: it needs vivid and v4l2loopback (video_nr=10), which
// the VM of tests/v4l2/run_in_vm.sh loads. Elsewhere it exits 77 (skipped),
// saying what is missing.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>

#include "v4l2_vm_util.h"

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  const bool vivid = !gonio::test::nodeNamed("vivid-000-vid-cap").empty();
  const bool loopback = access("/dev/video10", F_OK) == 0;
  if (!vivid || !loopback) {
    std::printf(
        "SKIP: needs vivid and v4l2loopback (video_nr=10) loaded: %s%s"
        "(tests/v4l2/run_in_vm.sh runs this in the VM)\n",
        vivid ? "" : "no vivid capture node; ", loopback ? "" : "no /dev/video10; ");
    return 77;
  }
  return RUN_ALL_TESTS();
}
