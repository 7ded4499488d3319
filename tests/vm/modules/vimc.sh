#!/bin/bash
# Builds vimc.ko (the virtual media-controller camera that libcamera's vimc
# pipeline handler drives) for the VM's kernel; Debian's kernel does not ship
# it. Run by `tests/vm/run-in-vm.sh --setup` (as root) with:
#   KVER          the cached kernel's release (6.1.0-58-amd64)
#   KPKG_VERSION  its Debian package version (6.1.194-1)
#   OUT           the folder that must receive vimc.ko
# The module is built out of tree from drivers/media/test-drivers/vimc of
# linux-source-X.Y and linux-headers-$KVER (+ its -common and linux-kbuild-X.Y),
# all of exactly KPKG_VERSION, fetched with apt-get download and unpacked into
# a temporary folder (nothing is installed, nothing downloaded is kept), with
# the compiler the kernel was built with (gcc-12). Idempotent: does nothing
# while OUT/vimc.ko exists.
set -euo pipefail

: "${KVER:?KVER (kernel release) not set}" "${KPKG_VERSION:?KPKG_VERSION not set}"
: "${OUT:?OUT (module folder) not set}"
die() { echo "vimc.sh: $*" >&2; exit 1; }

[ -f "$OUT/vimc.ko" ] && exit 0
mm=$(echo "$KVER" | cut -d. -f1,2)   # 6.1
common=${KVER%-*}-common             # 6.1.0-58-common
work=$(mktemp -d "${TMPDIR:-/var/tmp}/gonio-vimc.XXXXXX")
trap 'rm -rf "$work"' EXIT
chmod 755 "$work"   # apt-get download runs as _apt

# The headers, kbuild and the source tarball (about 155 MB; apt downloads as _apt).
fetch() {
  mkdir -p "$work/debs" && chmod 777 "$work/debs"
  echo "vimc.sh: downloading linux-source-$mm and linux-headers-$KVER ($KPKG_VERSION)" >&2
  (cd "$work/debs" && apt-get download "linux-headers-$KVER=$KPKG_VERSION" \
    "linux-headers-$common=$KPKG_VERSION" "linux-kbuild-$mm=$KPKG_VERSION" \
    "linux-source-$mm=$KPKG_VERSION" >&2) ||
    die "apt-get download of the $KPKG_VERSION kernel headers/source failed (apt-get update?)"
}

# The three header packages unpacked into one tree. Their relative symlinks
# (scripts, tools -> linux-kbuild) resolve inside it; the arch Makefile
# includes the common one by absolute path, which is pointed here.
unpack_headers() {
  local d
  for d in "$work"/debs/linux-headers-*.deb "$work"/debs/linux-kbuild-*.deb; do
    dpkg-deb -x "$d" "$work/hdr"
  done
  hdr=$work/hdr/usr/src/linux-headers-$KVER
  [ -f "$hdr/.config" ] || die "no .config in linux-headers-$KVER"
  sed -i "s#^include /usr/src/#include $work/hdr/usr/src/#" "$hdr/Makefile"
}

# vimc needs the media controller and subdev API built in, and the test
# pattern generator and vmalloc videobuf2 the kernel ships as modules.
check_config() {
  local c
  for c in MEDIA_CONTROLLER VIDEO_V4L2_SUBDEV_API; do
    grep -q "^CONFIG_$c=y" "$hdr/.config" || die "the kernel lacks CONFIG_$c=y"
  done
  for c in VIDEO_V4L2_TPG VIDEOBUF2_VMALLOC; do
    grep -qE "^CONFIG_$c=[ym]" "$hdr/.config" || die "the kernel lacks CONFIG_$c"
  done
}

# Only drivers/media/test-drivers/vimc out of the 140 MB source tarball.
unpack_source() {
  local deb path=linux-source-$mm/drivers/media/test-drivers/vimc
  deb=$(echo "$work"/debs/linux-source-*.deb)
  mkdir -p "$work/src"
  dpkg-deb --fsys-tarfile "$deb" | tar -xO "./usr/src/linux-source-$mm.tar.xz" |
    tar -xJ -C "$work/src" "$path" || die "cannot extract $path from $deb"
  src=$work/src/$path
}

# The compiler named in CONFIG_CC_VERSION_TEXT ("gcc-12 (Debian ...) 12.2.0").
compiler() {
  local text
  text=$(sed -n 's/^CONFIG_CC_VERSION_TEXT="\(.*\)"$/\1/p' "$hdr/.config")
  cc=${text%% *}
  command -v "$cc" > /dev/null || die "the kernel was built with '$text'; $cc is not installed"
  [ "$("$cc" --version | head -n 1)" = "$text" ] ||
    echo "vimc.sh: warning: kernel built with '$text', $cc is '$("$cc" --version | head -n 1)'" >&2
}

build() {
  make -C "$hdr" M="$src" CC="$cc" CONFIG_VIDEO_VIMC=m -j"$(nproc)" modules > "$work/build.log" 2>&1 ||
    { tail -n 30 "$work/build.log" >&2; die "make failed"; }
  [ -f "$src/vimc.ko" ] || die "make left no vimc.ko"
  grep -qa "vermagic=$KVER " "$src/vimc.ko" || die "vimc.ko's vermagic is not $KVER"
  strip --strip-debug "$src/vimc.ko"
  mkdir -p "$OUT"
  cp "$src/vimc.ko" "$OUT/vimc.ko.new" && mv "$OUT/vimc.ko.new" "$OUT/vimc.ko"
  echo "vimc.sh: built $OUT/vimc.ko from linux-source-$mm $KPKG_VERSION with $cc" >&2
}

fetch
unpack_headers
check_config
unpack_source
compiler
build
