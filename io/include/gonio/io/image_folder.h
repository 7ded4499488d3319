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
// 8-bit grey; error names the file when it cannot be decoded.
Result<cv::Mat> loadGreyImage(const std::string& path);

}  // namespace gonio::io
