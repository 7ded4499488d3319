# The Debian package (issue 9). package_deb packs the built binaries with
# cpack (seconds; no rebuild) and checks the package (file list, conffile,
# shlibdeps, lintian); package_systemd_vm installs it in the VM under systemd.
# Both only when the tools exist, so the plain test command pays little.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
find_program(GONIO_CPACK cpack)
if(GONIO_CPACK AND EXISTS /usr/bin/dpkg-deb)
  set(deb_dir ${PROJECT_BINARY_DIR}/package-test)
  add_test(NAME package_deb
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/build_debs.sh ${PROJECT_BINARY_DIR} ${deb_dir})
  set_tests_properties(package_deb PROPERTIES FIXTURES_SETUP gonio_deb TIMEOUT 300 RUN_SERIAL TRUE)
  add_test(NAME package_systemd_vm
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_package_vm.py ${deb_dir})
  set_tests_properties(package_systemd_vm PROPERTIES FIXTURES_REQUIRED gonio_deb
    ENVIRONMENT "GONIO_SOURCE_DIR=${PROJECT_SOURCE_DIR};GONIO_BINARY_DIR=${PROJECT_BINARY_DIR};GONIO_RUN_IN_VM=${GONIO_RUN_IN_VM}"
    TIMEOUT 1100 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
endif()
