# The Debian package (issue 9): `cmake --build build --target package` gives
# gonio_<version>_amd64.deb. Layout: gonio in /usr/bin, goniod in /usr/sbin,
# the rig config as the conffile /etc/goniod/goniod.yaml, the demo config in
# /usr/share/doc/gonio/examples, the DBC, Modbus map and targets in
# /usr/share/gonio, man pages from --help (help2man). Generated files are made
# at install time (cpack runs the install), so a plain build pays nothing.

set(GONIO_ETCDIR "/etc/goniod" CACHE PATH "goniod's configuration folder (absolute)")
set(GONIO_DATADIR "${CMAKE_INSTALL_DATADIR}/gonio")
set(GONIO_DOCDIR "${CMAKE_INSTALL_DATADIR}/doc/gonio")

install(FILES ${PROJECT_SOURCE_DIR}/config/goniod-rig.yaml DESTINATION ${GONIO_ETCDIR}
        RENAME goniod.yaml)
install(FILES ${PROJECT_SOURCE_DIR}/config/gonio.dbc ${PROJECT_SOURCE_DIR}/config/modbus-map.md
        DESTINATION ${GONIO_DATADIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/targets DESTINATION ${GONIO_DATADIR})
install(FILES ${PROJECT_SOURCE_DIR}/config/goniod.yaml DESTINATION ${GONIO_DOCDIR}/examples)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/config/calibration DESTINATION ${GONIO_DOCDIR}/examples)
install(FILES ${PROJECT_SOURCE_DIR}/README.md copyright DESTINATION ${GONIO_DOCDIR})

# Man pages and the changelog, gzipped without a timestamp (lintian), made when
# installing: help2man runs the just-built binaries' --help.
find_program(HELP2MAN help2man)
find_program(GZIP gzip REQUIRED)
set(gen ${CMAKE_CURRENT_BINARY_DIR}/gen)
install(CODE "
  file(MAKE_DIRECTORY \"${gen}\")
  execute_process(COMMAND \"${GZIP}\" -9nc \"${CMAKE_CURRENT_SOURCE_DIR}/changelog\"
                  OUTPUT_FILE \"${gen}/changelog.gz\" COMMAND_ERROR_IS_FATAL ANY)")
install(FILES ${gen}/changelog.gz DESTINATION ${GONIO_DOCDIR})
if(HELP2MAN)
  foreach(p IN ITEMS "gonio|1|$<TARGET_FILE:gonio>|vision goniometer command line"
                     "goniod|8|$<TARGET_FILE:goniod>|gonio measurement daemon"
                     "gonio-can-dbc|1|$<TARGET_FILE:gonio-can-dbc>|gonio CAN frame definitions")
    string(REPLACE "|" ";" f "${p}")
    list(GET f 0 name)
    list(GET f 1 sec)
    list(GET f 2 exe)
    list(GET f 3 what)
    install(CODE "
      execute_process(COMMAND \"${HELP2MAN}\" --no-info --no-discard-stderr
                        --version-string=${PROJECT_VERSION} --section=${sec}
                        \"--name=${what}\" -o \"${gen}/${name}.${sec}\" \"${exe}\"
                      COMMAND_ERROR_IS_FATAL ANY)
      execute_process(COMMAND \"${GZIP}\" -9nf \"${gen}/${name}.${sec}\" COMMAND_ERROR_IS_FATAL ANY)")
    install(FILES ${gen}/${name}.${sec}.gz DESTINATION ${CMAKE_INSTALL_MANDIR}/man${sec})
  endforeach()
else()
  message(STATUS "help2man not found: the package will have no man pages (scripts/install-deps.sh)")
endif()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME gonio)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_INSTALL_PREFIX /usr)  # the prefix cpack installs with (CPACK_SET_DESTDIR)
set(CPACK_SET_DESTDIR ON)  # absolute destinations (/etc, /lib/systemd) land in the package
set(CPACK_STRIP_FILES ON)
set(CPACK_PACKAGE_CONTACT "gonio maintainers <maintainers@users.noreply.gonio.example>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "vision goniometer: rotation angle from a camera and a checkerboard")
# The synopsis is CPACK_PACKAGE_DESCRIPTION_SUMMARY; this is the extended part.
set(CPACK_DEBIAN_PACKAGE_DESCRIPTION "gonio measures the rotation angle of a single axis (a rudder, a flap, a
turntable) from camera images of a printed checkerboard on it, after the
single-axis calibration of Dong et al. (2015). The package has the gonio
command line (capture, calibrate, measure) and the goniod daemon, which
publishes the angle over SocketCAN and Modbus as a systemd service.")
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
# systemd-sysusers/-tmpfiles and deb-systemd-invoke in the maintainer scripts.
set(CPACK_DEBIAN_PACKAGE_DEPENDS "systemd, init-system-helpers (>= 1.50)")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION TRUE)
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${CMAKE_CURRENT_SOURCE_DIR}/conffiles ${CMAKE_CURRENT_SOURCE_DIR}/postinst
    ${CMAKE_CURRENT_SOURCE_DIR}/prerm ${CMAKE_CURRENT_SOURCE_DIR}/postrm)
set(CPACK_PROJECT_CONFIG_FILE ${CMAKE_CURRENT_SOURCE_DIR}/cpack_project_config.cmake)
include(CPack)
