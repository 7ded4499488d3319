# systemd unit, sysusers and tmpfiles snippets, installed where Debian's
# systemd looks for them (override with -DSYSTEMD_UNITDIR=...).
set(SYSTEMD_UNITDIR "${CMAKE_INSTALL_PREFIX}/lib/systemd/system" CACHE PATH "systemd unit directory")
install(FILES goniod.service DESTINATION ${SYSTEMD_UNITDIR})
install(FILES goniod.sysusers DESTINATION ${CMAKE_INSTALL_PREFIX}/lib/sysusers.d RENAME goniod.conf)
install(FILES goniod.tmpfiles DESTINATION ${CMAKE_INSTALL_PREFIX}/lib/tmpfiles.d RENAME goniod.conf)
