#!/bin/bash
# ctest fixture of the package tests: packs the already built binaries with
# cpack (what `cmake --build build --target package` does after building
# everything) into OUT: gonio.deb (this version) and gonio-next.deb (the same
# build as version 0.1.0+1, for the upgrade test), and checks the package:
# lintian without errors, the file list (OUT/contents.txt).
#   build_debs.sh BINARY_DIR OUT
set -e
bin=$1; out=$2
rm -rf "$out"; mkdir -p "$out"
t0=$(date +%s.%N)
cpack --config "$bin/CPackConfig.cmake" -B "$out/std" > "$out/cpack.log" 2>&1 ||
  { cat "$out/cpack.log"; exit 1; }
t1=$(date +%s.%N)
GONIO_DEB_VERSION=0.1.0+1 cpack --config "$bin/CPackConfig.cmake" -B "$out/next" \
  >> "$out/cpack.log" 2>&1 || { cat "$out/cpack.log"; exit 1; }
mv "$out"/std/gonio_*_amd64.deb "$out/gonio.deb"
mv "$out"/next/gonio_*_amd64.deb "$out/gonio-next.deb"
echo "cpack: $(awk "BEGIN {print $t1 - $t0}") s"
dpkg-deb --contents "$out/gonio.deb" | awk '{print $1, $6}' > "$out/contents.txt"
dpkg-deb --field "$out/gonio.deb" Package Version Depends
for f in /usr/bin/gonio /usr/sbin/goniod /etc/goniod/goniod.yaml /lib/systemd/system/goniod.service \
         /usr/lib/sysusers.d/goniod.conf /usr/lib/tmpfiles.d/goniod.conf \
         /usr/share/gonio/gonio.dbc /usr/share/gonio/modbus-map.md /usr/share/doc/gonio/README.md \
         /usr/share/doc/gonio/examples/goniod.yaml /usr/share/man/man1/gonio.1.gz \
         /usr/share/man/man8/goniod.8.gz; do
  grep -q " \.$f\$" "$out/contents.txt" || { echo "FAIL: $f is not in the package"; exit 1; }
done
dpkg-deb --info "$out/gonio.deb" | grep -q '^ *Depends:.*libopencv' ||
  { echo "FAIL: Depends has no shlibdeps"; exit 1; }
dpkg-deb --ctrl-tarfile "$out/gonio.deb" | tar -xO ./conffiles | grep -qx /etc/goniod/goniod.yaml ||
  { echo "FAIL: /etc/goniod/goniod.yaml is not a conffile"; exit 1; }
if command -v lintian > /dev/null; then
  lintian --tag-display-limit 0 "$out/gonio.deb" > "$out/lintian.txt" 2>&1 || true
  cat "$out/lintian.txt"
  if grep -q '^E:' "$out/lintian.txt"; then echo "FAIL: lintian reports errors"; exit 1; fi
  echo "ok: lintian: no errors ($(grep -c '^W:' "$out/lintian.txt") warnings)"
else
  echo "lintian is not installed (scripts/install-deps.sh): not checked"
fi
echo "ok: $out/gonio.deb"
