// Writing output files so that no partial file ever exists: the contents go
// to a temporary file in the same directory, which is fsync'ed and renamed
// over the target (rename(2) is atomic within one file system), then the
// directory is fsync'ed so the new name survives a power cut.
#pragma once

#include <string>
#include <vector>

#include "gonio/io/result.h"

namespace gonio::io {

// On failure nothing is left behind (the temporary file is removed) and the
// message names `path`. A symbolic link is followed: its target is replaced,
// the link stays. A path that names something other than a regular file or
// nothing (a FIFO, a terminal, /dev/stdout) is written in place, never
// replaced.
Status writeFileAtomically(const std::string& path, const std::string& contents);

// All `size` bytes to `fd` (retrying short writes and EINTR); the error is
// the system's reason.
Status writeAll(int fd, const char* data, size_t size);

// `path` with its symbolic links followed (the file an output really
// replaces; dangling links resolve to the missing target).
Result<std::string> resolveOutputPath(const std::string& path);

// Before any work: refuses an output that is one of `inputs` (after links
// are followed), a folder, or in a folder that does not exist or is not
// writable; the message names the output.
Status checkOutputPath(const std::string& out, const std::vector<std::string>& inputs);

// Input files are read whole; this bounds the memory one may take.
constexpr unsigned long long kMaxInputFileBytes = 1ull << 30;  // 1 GiB

// Whole file as a string; error names `path` (missing, unreadable, a directory,
// larger than kMaxInputFileBytes).
Result<std::string> readWholeFile(const std::string& path);

}  // namespace gonio::io
