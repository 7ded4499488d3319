// What `gonio cameras` prints for one backend (private to cli/src): as text,
// and as JSON for scripts.
#pragma once

#include <string>
#include <vector>

#include "gonio/camera/factory.h"

namespace gonio::cli {

struct BackendListing {
  std::string backend;
  bool built = false;
  bool ok = false;    // listCameras answered
  std::string error;  // when it did not
  std::vector<camera::CameraInfo> cameras;
};

// "aravis: 1 camera(s)\n  DEVICE\n    model ...\n    mode    Mono8 640x480 1-120 fps\n"
std::string listingText(const BackendListing& listing);
// {"backends": [{"backend": ..., "built": ..., "ok": ..., "error": ..., "cameras": [...]}]}
std::string listingJson(const std::vector<BackendListing>& listings);

}  // namespace gonio::cli
