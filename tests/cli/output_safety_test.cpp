// Outputs never clobber what they should not: a symbolic link is written
// through (the link stays), a FIFO or a device is written in place (never
// replaced by a file), and an --out that names an input, a folder or an
// unwritable place is refused before any work (issue 10, findings 1 and 2).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "cli_util.h"
#include "gonio/io/atomic_file.h"

namespace gonio::cli {
namespace {

namespace fs = std::filesystem;
using test::slurp;
using test::spit;
using test::TempDir;

TEST(AtomicFile, ReplacesContentsAndLeavesNoTemporaryFile) {
  TempDir dir;
  ASSERT_TRUE(io::writeFileAtomically(dir / "f.txt", "one").ok());
  ASSERT_TRUE(io::writeFileAtomically(dir / "f.txt", "two").ok());
  EXPECT_EQ(slurp(dir / "f.txt"), "two");
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    ++files;
    EXPECT_EQ(e.path().filename(), "f.txt");
  }
  EXPECT_EQ(files, 1);
}

TEST(AtomicFile, FailureNamesThePathAndWritesNothing) {
  TempDir dir;
  auto st = io::writeFileAtomically(dir / "missing/f.txt", "x");
  ASSERT_FALSE(st.ok());
  EXPECT_CONTAINS(st.error(), dir / "missing/f.txt");
  EXPECT_FALSE(std::filesystem::exists(dir / "missing"));
  auto d = io::writeFileAtomically(dir.path(), "x");
  ASSERT_FALSE(d.ok());
  EXPECT_CONTAINS(d.error(), "is a directory");
}

TEST(OutputSafety, ASymbolicLinkIsWrittenThroughAndStaysALink) {
  TempDir d;
  spit(d / "real.csv", "old\n");
  fs::create_symlink("real.csv", d / "link.csv");  // relative, as users make them
  ASSERT_TRUE(io::writeFileAtomically(d / "link.csv", "new\n").ok());
  EXPECT_TRUE(fs::is_symlink(d / "link.csv"));
  EXPECT_EQ(slurp(d / "real.csv"), "new\n");
  // a dangling link creates its target
  fs::create_symlink(d / "later.csv", d / "dangling.csv");
  ASSERT_TRUE(io::writeFileAtomically(d / "dangling.csv", "made\n").ok());
  EXPECT_TRUE(fs::is_symlink(d / "dangling.csv"));
  EXPECT_EQ(slurp(d / "later.csv"), "made\n");
}

TEST(OutputSafety, AFifoIsWrittenInPlaceNotReplaced) {
  TempDir d;
  const std::string fifo = d / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::string got;
  std::thread reader([&] {
    std::ifstream in(fifo);
    got.assign(std::istreambuf_iterator<char>(in), {});
  });
  const auto st = io::writeFileAtomically(fifo, "through the pipe\n");
  reader.join();
  ASSERT_TRUE(st.ok()) << st.error();
  EXPECT_EQ(got, "through the pipe\n");
  EXPECT_TRUE(fs::is_fifo(fifo)) << "the FIFO was replaced";
}

TEST(OutputSafety, CheckRefusesInputsFoldersAndMissingFolders) {
  TempDir d;
  spit(d / "cal.yaml", "x");
  fs::create_symlink("cal.yaml", d / "alias.yaml");
  fs::create_directory(d / "folder");
  struct Case {
    std::string out, expect;
  };
  for (const Case& c :
       {Case{d / "cal.yaml", "is also an input"},
        Case{d / "alias.yaml", "is also an input"},  // through the link
        Case{d / "./folder/../cal.yaml", "is also an input"}, Case{d / "folder", "is a folder"},
        Case{d / "missing/out.csv", "does not exist"}, Case{"", "empty"},
        Case{"/proc/gonio-out.csv", "cannot write"}}) {
    const auto st = io::checkOutputPath(c.out, {d / "cal.yaml"});
    ASSERT_FALSE(st.ok()) << c.out;
    EXPECT_CONTAINS(st.error(), c.expect);
  }
  EXPECT_TRUE(io::checkOutputPath(d / "new.csv", {d / "cal.yaml"}).ok());
  EXPECT_TRUE(io::checkOutputPath(d / "folder/new.csv", {d / "cal.yaml", ""}).ok());
}

// Each command refuses an --out that is one of its inputs, with one line
// naming it, before any work, and the input is unchanged.
TEST(OutputSafety, CommandsRefuseToOverwriteTheirInputs) {
  TempDir d;
  ASSERT_RUN_OK(test::runGonio(d, {"simulate", "--out", "sim", "--points-only",
                                   "--calibration-frames", "8", "--frames", "5", "--seed", "1"}));
  const std::string axis = "sim/truth_axis.yaml", target = "sim/target.yaml",
                    points = "sim/test_points.csv", calib = "sim/calib_points.csv";
  const std::vector<std::vector<std::string>> runs = {
      {"measure", "--calibration", axis, "--points", points, "--out", axis},
      {"measure", "--calibration", axis, "--points", points, "--out", points},
      {"calibrate", "axis", "--target", target, "--points", calib, "--image-size", "640x480",
       "--out", target},
      {"calibrate", "axis", "--target", target, "--points", calib, "--image-size", "640x480",
       "--intrinsics", axis, "--out", axis},
      {"calibrate", "intrinsics", "--target", target, "--points", calib, "--image-size", "640x480",
       "--out", calib},
  };
  for (const auto& args : runs) {
    const std::string victim = args.back();
    const std::string before = slurp(d / victim);
    const auto r = test::runGonio(d, args);
    EXPECT_NE(r.code, 0) << test::describe(r);
    const auto errors = r.errorLines();
    ASSERT_EQ(errors.size(), 1u) << test::describe(r);
    EXPECT_CONTAINS(errors[0], victim);
    EXPECT_CONTAINS(errors[0], "is also an input");
    EXPECT_EQ(slurp(d / victim), before) << victim << " was changed";
  }
  const auto r =
      test::runGonio(d, {"measure", "--calibration", axis, "--points", points, "--out", ""});
  EXPECT_NE(r.code, 0) << test::describe(r);
}

}  // namespace
}  // namespace gonio::cli
