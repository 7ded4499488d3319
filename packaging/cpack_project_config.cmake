# Read by cpack at packaging time: GONIO_DEB_VERSION=... in the environment
# gives a package of another version from the same build (the upgrade test's
# "newer build", tests/package/build_debs.sh).
if(DEFINED ENV{GONIO_DEB_VERSION})
  set(CPACK_PACKAGE_VERSION "$ENV{GONIO_DEB_VERSION}")
  set(CPACK_DEBIAN_PACKAGE_VERSION "$ENV{GONIO_DEB_VERSION}")
endif()
