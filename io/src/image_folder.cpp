#include "gonio/io/image_folder.h"

#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <optional>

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

namespace {

std::uint32_t bigEndian(const std::string& b, size_t at, int bytes) {
  std::uint32_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | static_cast<unsigned char>(b[at + i]);
  return v;
}

// PNG: the 8-byte signature, then the IHDR chunk: length, "IHDR", width, height.
std::optional<ImageSize> pngSize(const std::string& b) {
  static const char kSig[] = "\x89PNG\r\n\x1a\n";
  if (b.size() < 24 || b.compare(0, 8, kSig, 8) != 0 || b.compare(12, 4, "IHDR") != 0)
    return std::nullopt;
  const std::uint32_t w = bigEndian(b, 16, 4), h = bigEndian(b, 20, 4);
  if (w == 0 || h == 0 || w > 0x7fffffff || h > 0x7fffffff) return std::nullopt;
  return ImageSize{static_cast<int>(w), static_cast<int>(h)};
}

// JPEG: walk the marker segments to the first start-of-frame (SOF0..SOF15
// but DHT C4, JPG C8, DAC CC): length, precision, height, width.
std::optional<ImageSize> jpegSize(const std::string& b) {
  if (b.size() < 4 || static_cast<unsigned char>(b[0]) != 0xFF ||
      static_cast<unsigned char>(b[1]) != 0xD8)
    return std::nullopt;
  size_t i = 2;
  while (i + 4 <= b.size()) {
    if (static_cast<unsigned char>(b[i]) != 0xFF) return std::nullopt;
    const unsigned m = static_cast<unsigned char>(b[i + 1]);
    if (m == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    if (m == 0x01 || (m >= 0xD0 && m <= 0xD7)) {  // no length
      i += 2;
      continue;
    }
    const std::uint32_t len = bigEndian(b, i + 2, 2);
    if (len < 2) return std::nullopt;
    if (m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC) {
      if (i + 9 > b.size()) return std::nullopt;
      const std::uint32_t h = bigEndian(b, i + 5, 2), w = bigEndian(b, i + 7, 2);
      if (w == 0 || h == 0) return std::nullopt;  // a DNL height: not supported
      return ImageSize{static_cast<int>(w), static_cast<int>(h)};
    }
    i += 2 + len;
  }
  return std::nullopt;
}

std::string sizeText(long long w, long long h) {
  return std::to_string(w) + "x" + std::to_string(h);
}

}  // namespace

Result<ImageSize> imageSizeFromHeader(const std::string& bytes, const std::string& what) {
  if (auto s = pngSize(bytes)) return *s;
  if (auto s = jpegSize(bytes)) return *s;
  return Error{what + ": cannot decode image (not a valid PNG/JPEG file: no size in its header)"};
}

Result<cv::Mat> loadGreyImage(const std::string& path, const ImageLimits& limits) {
  auto bytes = readWholeFile(path);
  if (!bytes) return Error{bytes.error()};
  auto size = imageSizeFromHeader(bytes.value(), path);
  if (!size) return Error{size.error()};
  const long long pixels = static_cast<long long>(size->width) * size->height;
  if (pixels > limits.max_pixels)
    return Error{path + ": image is " + sizeText(size->width, size->height) + " (" +
                 std::to_string(pixels / 1000000) + " megapixels), above the limit of " +
                 std::to_string(limits.max_pixels / 1000000) + " megapixels; not decoded"};
  if (limits.width > 0 && (size->width != limits.width || size->height != limits.height))
    return Error{path + ": image is " + sizeText(size->width, size->height) + ", " +
                 (limits.size_of.empty() ? "expected" : limits.size_of + " is for") + " " +
                 sizeText(limits.width, limits.height) + "; not decoded"};
  // The file's bytes as they are (a header, no copy).
  const cv::Mat buf(1, static_cast<int>(bytes->size()), CV_8U, bytes->data());
  cv::Mat img;
  try {
    img = cv::imdecode(buf, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception&) {
    img.release();
  }
  if (img.empty()) return Error{path + ": cannot decode image (not a valid PNG/JPEG file)"};
  if (img.cols != size->width || img.rows != size->height)
    return Error{path + ": decodes to " + sizeText(img.cols, img.rows) + ", its header says " +
                 sizeText(size->width, size->height)};
  return img;
}

}  // namespace gonio::io
