#include "gonio/io/image_folder.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>

#include "gonio/io/atomic_file.h"

namespace gonio::io {

namespace fs = std::filesystem;

Result<std::vector<ImageFile>> listImages(const std::string& dir) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) return Error{dir + ": no such folder"};
  if (!fs::is_directory(dir, ec))
    return Error{dir + ": not a folder (--images wants a folder of PNG/JPEG files)"};
  std::map<std::string, std::string> by_frame;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file()) continue;
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    if (ext != ".png" && ext != ".jpg" && ext != ".jpeg") continue;
    const std::string frame = e.path().stem().string();
    if (by_frame.count(frame))
      return Error{dir + ": two images for frame '" + frame + "' (" +
                   fs::path(by_frame[frame]).filename().string() + ", " +
                   e.path().filename().string() + ")"};
    by_frame[frame] = e.path().string();
  }
  if (ec) return Error{dir + ": cannot list: " + ec.message()};
  if (by_frame.empty()) return Error{dir + ": no PNG or JPEG images in this folder"};
  std::vector<ImageFile> out;
  for (const auto& [frame, path] : by_frame) out.push_back({path, frame});
  return out;
}

Result<cv::Mat> loadGreyImage(const std::string& path) {
  auto bytes = readWholeFile(path);
  if (!bytes) return Error{bytes.error()};
  // The file's bytes as they are (a header, no copy).
  const cv::Mat buf(1, static_cast<int>(bytes->size()), CV_8U, bytes->data());
  cv::Mat img;
  try {
    img = cv::imdecode(buf, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception&) {
    img.release();
  }
  if (img.empty()) return Error{path + ": cannot decode image (not a valid PNG/JPEG file)"};
  return img;
}

}  // namespace gonio::io
