# systemd unit, sysusers and tmpfiles snippets, installed where Debian 12's
# systemd looks for them (pkg-config systemd: systemdsystemunitdir, sysusersdir,
# tmpfilesdir); override with -DGONIO_SYSTEMD_UNITDIR=... The unit is absolute
# (/lib, Debian 12's place for packaged units), the snippets under the prefix
# (/usr/lib in the package).
set(GONIO_SYSTEMD_UNITDIR "/lib/systemd/system" CACHE PATH "systemd unit directory")
install(FILES goniod.service DESTINATION ${GONIO_SYSTEMD_UNITDIR})
install(FILES goniod.sysusers DESTINATION lib/sysusers.d RENAME goniod.conf)
install(FILES goniod.tmpfiles DESTINATION lib/tmpfiles.d RENAME goniod.conf)
