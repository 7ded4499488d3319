// A YAML mapping's keys, checked the same way in every file gonio reads
// (targets, goniod.yaml, state files): yaml-cpp keeps a repeated key and
// answers lookups with the first, so `tare_deg: 1` then `tare_deg: 2` would
// silently mean 1.
#pragma once

#include <yaml-cpp/yaml.h>

#include <optional>
#include <set>
#include <string>

namespace gonio::io {

// The first key given twice in `map` (not recursive), if any.
inline std::optional<std::string> repeatedKey(const YAML::Node& map) {
  if (!map.IsMap()) return std::nullopt;
  std::set<std::string> seen;
  for (const auto& kv : map) {
    const std::string k = kv.first.IsScalar() ? kv.first.Scalar() : std::string("?");
    if (!seen.insert(k).second) return k;
  }
  return std::nullopt;
}

}  // namespace gonio::io
