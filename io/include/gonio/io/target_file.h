// Target files (YAML, read with yaml-cpp):
//   type: checkerboard      # the only type so far
//   cols: 6                 # inner corners along x
//   rows: 8                 # inner corners along y
//   square_mm: 30.0         # grid pitch
// Unknown keys are an error (a typo such as `square: 30` must not silently
// give a default). Errors name the file and the key.
#pragma once

#include <string>

#include "gonio/io/result.h"
#include "gonio/vision/target.h"

namespace gonio::io {

Result<vision::Target> readTargetFile(const std::string& path);
// Same rules, from text; `name` is used in messages in place of the path.
Result<vision::Target> parseTargetYaml(const std::string& text, const std::string& name);

std::string targetYaml(const vision::Target& target);
Status writeTargetFile(const std::string& path, const vision::Target& target);

const char* targetTypeName(vision::Target::Type type);  // "checkerboard"

}  // namespace gonio::io
