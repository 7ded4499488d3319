// Writing output files so that no partial file ever exists: the contents go
// to a temporary file in the same directory, which is fsync'ed and renamed
// over the target (rename(2) is atomic within one file system), then the
// directory is fsync'ed so the new name survives a power cut.
#pragma once

#include <string>

#include "gonio/io/result.h"

namespace gonio::io {

// On failure nothing is left behind (the temporary file is removed) and the
// message names `path`.
Status writeFileAtomically(const std::string& path, const std::string& contents);

// Input files are read whole; this bounds the memory one may take.
constexpr unsigned long long kMaxInputFileBytes = 1ull << 30;  // 1 GiB

// Whole file as a string; error names `path` (missing, unreadable, a directory,
// larger than kMaxInputFileBytes).
Result<std::string> readWholeFile(const std::string& path);

}  // namespace gonio::io
