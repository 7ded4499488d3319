// The `gonio` command line: everything lives in gonio::cli (cli/src/cli.cpp builds the
// app; cmd_*.cpp hold the commands).
#include "gonio/cli/cli.h"

int main(int argc, char** argv) { return gonio::cli::runGonio(argc, argv); }
