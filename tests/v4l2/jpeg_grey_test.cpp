// The MJPG decoder of the V4L2 backend: a good frame decodes to the same grey
// image OpenCV gives; a frame cut short or overwritten while it was read (as
// v4l2loopback's shared buffers do when the reader is late, and UVC cameras
// when USB bandwidth runs out) is refused, never delivered.
#include "v4l2/jpeg_grey.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace gonio::camera {
namespace {

std::vector<unsigned char> jpegOf(int seed) {
  cv::Mat img(240, 320, CV_8UC1);
  cv::randu(img, 0, 255);
  cv::GaussianBlur(img, img, cv::Size(0, 0), 2.0 + seed);
  cv::circle(img, {100 + 20 * seed, 120}, 40, cv::Scalar(250), -1);
  std::vector<unsigned char> buf;
  EXPECT_TRUE(cv::imencode(".jpg", img, buf, {cv::IMWRITE_JPEG_QUALITY, 90}));
  return buf;
}

TEST(JpegGrey, AGoodFrameDecodesAsOpenCvDecodesIt) {
  const auto buf = jpegOf(0);
  cv::Mat out;
  std::string why;
  ASSERT_TRUE(decodeJpegGrey(buf.data(), buf.size(), 320, 240, &out, &why)) << why;
  const cv::Mat ref = cv::imdecode(buf, cv::IMREAD_GRAYSCALE);
  ASSERT_EQ(out.type(), CV_8UC1);
  EXPECT_EQ(cv::norm(out, ref, cv::NORM_INF), 0.0);
}

TEST(JpegGrey, AFrameCutShortIsRefused) {
  const auto buf = jpegOf(0);
  for (double keep : {0.9, 0.5, 0.1}) {
    cv::Mat out;
    std::string why;
    const auto n = static_cast<std::size_t>(keep * buf.size());
    EXPECT_FALSE(decodeJpegGrey(buf.data(), n, 320, 240, &out, &why)) << keep;
    EXPECT_NE(why.find("corrupt JPEG frame"), std::string::npos) << why;
  }
}

// The start of one frame with the rest of another: what a buffer the writer
// overwrote while the reader decoded it holds.
TEST(JpegGrey, ATornFrameIsRefused) {
  const auto a = jpegOf(0), b = jpegOf(1);
  int refused = 0, tried = 0;
  for (double cut : {0.3, 0.5, 0.7}) {
    std::vector<unsigned char> torn(a.begin(), a.begin() + static_cast<long>(cut * a.size()));
    torn.insert(torn.end(), b.begin() + static_cast<long>(cut * b.size()), b.end());
    cv::Mat out;
    std::string why;
    ++tried;
    refused += !decodeJpegGrey(torn.data(), torn.size(), 320, 240, &out, &why);
  }
  EXPECT_EQ(refused, tried);
}

TEST(JpegGrey, TheWrongSizeOrNotAJpegIsRefused) {
  const auto buf = jpegOf(0);
  cv::Mat out;
  std::string why;
  EXPECT_FALSE(decodeJpegGrey(buf.data(), buf.size(), 640, 480, &out, &why));
  EXPECT_NE(why.find("320x240, not 640x480"), std::string::npos) << why;
  const std::vector<unsigned char> junk(1000, 0x42);
  EXPECT_FALSE(decodeJpegGrey(junk.data(), junk.size(), 320, 240, &out, &why));
  EXPECT_NE(why.find("corrupt JPEG frame"), std::string::npos) << why;
}

}  // namespace
}  // namespace gonio::camera
