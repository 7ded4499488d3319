// The `gonio` command line. Exit codes: 0 success, 1 bad input or processing
// failure (one line on stderr naming the file and the problem; no output
// file is written), 2 usage error (unknown option, missing or conflicting
// arguments, unknown --loss / --placement ...).
#pragma once

namespace gonio::cli {

constexpr int kExitOk = 0;
constexpr int kExitInput = 1;
constexpr int kExitUsage = 2;

int runGonio(int argc, char** argv);

}  // namespace gonio::cli
