// A camera's JPEG frame decoded to 8-bit grey by libjpeg, strictly: a frame
// libjpeg has to warn about (data cut short, a segment overwritten while it
// was read, extraneous bytes) is refused, never delivered as a picture.
// cv::imdecode would return such a frame with its lower part grey or made of
// another frame, and say nothing.
#pragma once

#include <cstddef>
#include <opencv2/core.hpp>
#include <string>

namespace gonio::camera {

// True with *out (width x height, CV_8UC1); false with *why.
bool decodeJpegGrey(const unsigned char* data, std::size_t size, int width, int height,
                    cv::Mat* out, std::string* why);

}  // namespace gonio::camera
