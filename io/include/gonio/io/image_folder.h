// Image folders: PNG and JPEG files (.png, .jpg, .jpeg, any case), frame name
// = file name without extension, frames in name order (byte-wise). Other
// files are ignored; two images with the same frame name are an error.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "gonio/io/result.h"

namespace gonio::io {

struct ImageFile {
  std::string path;
  std::string frame;
};

Result<std::vector<ImageFile>> listImages(const std::string& dir);

// The largest image decoded by default: 50 megapixels (an 8192 x 6104
// sensor). A decoded grey image costs one byte per pixel, and the detector
// a few times that (bench/README.md, "Image limits").
inline constexpr long long kDefaultMaxImagePixels = 50'000'000;

struct ImageLimits {
  long long max_pixels = kDefaultMaxImagePixels;
  int width = 0, height = 0;  // the size every image must have; 0: any
  std::string size_of;        // what set that size, for the message ("the calibration X")
};

struct ImageSize {
  int width = 0, height = 0;
};
// The size a PNG or JPEG file declares in its header (IHDR; a JPEG's SOF
// marker), read without decoding; error names `what`.
Result<ImageSize> imageSizeFromHeader(const std::string& bytes, const std::string& what);

// 8-bit grey; error names the file when it cannot be decoded, or when its
// header declares more than `limits.max_pixels` or another size than
// `limits` asks for (refused before anything is decoded).
Result<cv::Mat> loadGreyImage(const std::string& path, const ImageLimits& limits = {});

}  // namespace gonio::io
