// Images are sized from their header before anything is decoded: one above
// the pixel limit (a 20000x20000 PNG is 435 KB on disk and 400 MB decoded) or
// of the wrong size is refused naming the file (issue 10, finding 3).
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "cli_util.h"
#include "gonio/io/image_folder.h"

namespace gonio::cli {
namespace {

namespace fs = std::filesystem;
using test::slurp;
using test::spit;
using test::TempDir;

std::string encoded(const char* ext, int w, int h) {
  std::vector<unsigned char> buf;
  cv::Mat img(h, w, CV_8UC1, cv::Scalar(128));
  EXPECT_TRUE(cv::imencode(ext, img, buf));
  return std::string(buf.begin(), buf.end());
}

void putBigEndian(std::string* b, size_t at, std::uint32_t v, int bytes) {
  for (int i = bytes - 1; i >= 0; --i, v >>= 8) (*b)[at + i] = static_cast<char>(v & 0xFF);
}

// A small PNG whose header claims w x h (the decoder would believe it).
std::string pngClaiming(int w, int h) {
  std::string b = encoded(".png", 8, 8);
  putBigEndian(&b, 16, w, 4);
  putBigEndian(&b, 20, h, 4);
  return b;
}

TEST(ImageLimits, TheHeaderGivesTheSizeOfPngAndJpeg) {
  for (auto [w, h] : {std::pair{640, 480}, {1, 1}, {3000, 7}, {7, 3000}}) {
    for (const char* ext : {".png", ".jpg"}) {
      auto s = io::imageSizeFromHeader(encoded(ext, w, h), "x");
      ASSERT_TRUE(s.ok()) << ext << " " << s.error();
      EXPECT_EQ(s->width, w) << ext;
      EXPECT_EQ(s->height, h) << ext;
    }
  }
  for (const std::string& junk : {std::string(), std::string("hello"), std::string(100, '\xFF'),
                                  encoded(".png", 4, 4).substr(0, 20)}) {
    auto s = io::imageSizeFromHeader(junk, "junk.png");
    ASSERT_FALSE(s.ok());
    EXPECT_CONTAINS(s.error(), "junk.png");
  }
}

TEST(ImageLimits, AnImageAboveTheLimitIsRefusedBeforeDecoding) {
  TempDir d;
  spit(d / "huge.png", pngClaiming(20000, 20000));
  auto r = io::loadGreyImage(d / "huge.png");
  ASSERT_FALSE(r.ok());
  EXPECT_CONTAINS(r.error(), d / "huge.png");
  EXPECT_CONTAINS(r.error(), "20000x20000");
  EXPECT_CONTAINS(r.error(), "not decoded");
  // the limit is the caller's
  spit(d / "vga.png", encoded(".png", 640, 480));
  EXPECT_TRUE(io::loadGreyImage(d / "vga.png").ok());
  io::ImageLimits tight;
  tight.max_pixels = 100'000;
  EXPECT_FALSE(io::loadGreyImage(d / "vga.png", tight).ok());
}

TEST(ImageLimits, AWrongSizeIsRefusedNamingWhatSetTheSize) {
  TempDir d;
  spit(d / "big.png", encoded(".png", 1280, 960));
  io::ImageLimits l;
  l.width = 640;
  l.height = 480;
  l.size_of = "the calibration axis.yaml";
  auto r = io::loadGreyImage(d / "big.png", l);
  ASSERT_FALSE(r.ok());
  EXPECT_CONTAINS(r.error(), "1280x960, the calibration axis.yaml is for 640x480");
}

// Through the commands: one line naming the file; --max-image-mpx moves the limit.
TEST(ImageLimits, CommandsRefuseHugeImagesWithOneLine) {
  TempDir d;
  ASSERT_RUN_OK(test::runGonio(d, {"simulate", "--out", "sim", "--calibration-frames", "4",
                                   "--frames", "2", "--seed", "2"}));
  spit(d / "sim/calib/c001.png", pngClaiming(20000, 20000));
  const auto cal = test::runGonio(d, {"calibrate", "intrinsics", "--target", "sim/target.yaml",
                                      "--images", "sim/calib", "--out", "intr.yaml"});
  EXPECT_NE(cal.code, 0) << test::describe(cal);
  ASSERT_EQ(cal.errorLines().size(), 1u) << test::describe(cal);
  EXPECT_CONTAINS(cal.errorLines()[0], "c001.png");
  EXPECT_CONTAINS(cal.errorLines()[0], "megapixels");
  EXPECT_FALSE(fs::exists(d / "intr.yaml"));
  const auto me = test::runGonio(d, {"measure", "--calibration", "sim/truth_axis.yaml", "--images",
                                     "sim/test", "--max-image-mpx", "0.1", "--out", "angles.csv"});
  EXPECT_NE(me.code, 0) << test::describe(me);
  ASSERT_EQ(me.errorLines().size(), 1u) << test::describe(me);
  EXPECT_CONTAINS(me.errorLines()[0], "above the limit");
}

}  // namespace
}  // namespace gonio::cli
