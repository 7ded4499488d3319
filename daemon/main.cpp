// goniod: thin main; everything is in gonio::daemon (linked by the tests).
#include "gonio/daemon/daemon.h"

int main(int argc, char** argv) { return gonio::daemon::goniodMain(argc, argv); }
