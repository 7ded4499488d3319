// The `gonio` command line: everything lives in gonio::app (daemon/src/cli.cpp).
#include "gonio/app/cli.h"

int main(int argc, char** argv) { return gonio::app::runGonio(argc, argv); }
