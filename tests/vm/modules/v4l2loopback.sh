#!/bin/bash
# Builds v4l2loopback.ko for the VM's kernel (run by `run-in-vm.sh --setup`, as
# root). Debian's kernel has no v4l2loopback; this builds it out of tree from
# the source in Debian 12's v4l2loopback-dkms (0.12.7-2; DKMS itself is not
# installed and builds nothing for the host) against linux-headers-$KVER of
# exactly the VM kernel's version, with the compiler the kernel was built with
# (gcc-12). The packages are downloaded and unpacked, not installed, and the
# downloads are not kept. Idempotent: an $OUT/v4l2loopback.ko for $KVER is
# kept as it is.
#
# Environment (from run-in-vm.sh): KVER (e.g. 6.1.0-58-amd64), KPKG_VERSION
# (its Debian version, e.g. 6.1.194-1), OUT (the folder for v4l2loopback.ko).
set -euo pipefail
: "${KVER:?}" "${KPKG_VERSION:?}" "${OUT:?}"
NAME=v4l2loopback
die() { echo "$NAME.sh: $*" >&2; exit 1; }

vermagic() { tr '\0' '\n' < "$1" | sed -n 's/^vermagic=\([^ ]*\) .*/\1/p' | head -n 1; }
if [ -f "$OUT/$NAME.ko" ] && [ "$(vermagic "$OUT/$NAME.ko")" = "$KVER" ]; then
  echo "$NAME.sh: $OUT/$NAME.ko is built for $KVER"
  exit 0
fi

WORK=$(mktemp -d "${TMPDIR:-/tmp}/gonio-$NAME.XXXXXX")
chmod 755 "$WORK"
trap 'rm -rf "$WORK"' EXIT
mkdir -p "$WORK/debs" "$WORK/hdr" "$WORK/src"
chmod 777 "$WORK/debs"   # apt-get download runs as _apt

download() {   # packages, into $WORK/debs (a second try after apt-get update)
  (cd "$WORK/debs" && { apt-get download "$@" || { apt-get update && apt-get download "$@"; }; }) >&2 ||
    die "cannot download $* (if Debian has moved past the VM's kernel $KPKG_VERSION, remove the VM cache and run --setup again)"
}

# The headers of exactly the VM kernel, and the packages they need: the
# arch-independent -common headers and the kbuild tools (fixdep, modpost) of
# the same version. Their names come from the headers package's Depends.
download "linux-headers-$KVER=$KPKG_VERSION" v4l2loopback-dkms
deps=$(dpkg-deb -f "$WORK"/debs/linux-headers-"$KVER"_*.deb Depends | tr ',' '\n' |
  sed -n 's/^ *\(linux-headers-[^ ]*-common\|linux-kbuild-[^ ]*\).*/\1/p')
[ -n "$deps" ] || die "linux-headers-$KVER names no -common or kbuild package"
# shellcheck disable=SC2046
download $(for d in $deps; do echo "$d=$KPKG_VERSION"; done)
for d in "$WORK"/debs/*.deb; do
  case $d in
    */v4l2loopback-dkms_*) dpkg-deb -x "$d" "$WORK/src" ;;
    *)
      v=$(dpkg-deb -f "$d" Version)
      [ "$v" = "$KPKG_VERSION" ] || die "$(basename "$d") is version $v, the kernel $KPKG_VERSION"
      dpkg-deb -x "$d" "$WORK/hdr" ;;
  esac
done
hdr=$WORK/hdr/usr/src/linux-headers-$KVER
[ -f "$hdr/.config" ] || die "no .config in linux-headers-$KVER"
grep -qE '^CONFIG_VIDEO_DEV=[ym]' "$hdr/.config" || die "the kernel $KVER has no V4L2 (CONFIG_VIDEO_DEV)"
# The arch headers' Makefile includes the -common headers by absolute path
# under /usr/src: point it here (their links to the kbuild tools are relative).
sed -i "s#^include /usr/src/#include $WORK/hdr/usr/src/#" "$hdr/Makefile"
src=$(echo "$WORK"/src/usr/src/$NAME-*)
[ -f "$src/$NAME.c" ] || die "no $NAME.c in v4l2loopback-dkms"

# The kernel's compiler, from CONFIG_CC_VERSION_TEXT ("gcc-12 (Debian ...) 12.2.0").
cctext=$(sed -n 's/^CONFIG_CC_VERSION_TEXT="\(.*\)"$/\1/p' "$hdr/.config")
cc=${cctext%% *}
for t in "$cc" make strip; do
  command -v "$t" > /dev/null || die "$t is not installed (scripts/install-deps.sh installs it)"
done
[ "$("$cc" --version | head -n 1)" = "$cctext" ] ||
  echo "$NAME.sh: warning: the kernel was built with '$cctext', this is '$("$cc" --version | head -n 1)'" >&2
if ldd "$WORK"/hdr/usr/lib/linux-kbuild-*/scripts/mod/modpost 2>&1 | grep -q 'not found'; then
  die "the kbuild tools need libraries that are missing: $(ldd "$WORK"/hdr/usr/lib/linux-kbuild-*/scripts/mod/modpost | grep 'not found' | xargs)"
fi

log=$WORK/make.log
make -C "$hdr" M="$src" CC="$cc" -j"$(nproc)" modules > "$log" 2>&1 ||
  { tail -n 30 "$log" >&2; die "the build failed"; }
[ "$(vermagic "$src/$NAME.ko")" = "$KVER" ] || die "$NAME.ko has vermagic '$(vermagic "$src/$NAME.ko")', not $KVER"
mkdir -p "$OUT"
strip --strip-debug -o "$OUT/$NAME.ko.new" "$src/$NAME.ko"
mv "$OUT/$NAME.ko.new" "$OUT/$NAME.ko"
echo "$NAME.sh: built $OUT/$NAME.ko from v4l2loopback-dkms $(dpkg-deb -f "$WORK"/debs/v4l2loopback-dkms_*.deb Version) and linux-headers-$KVER $KPKG_VERSION with $cctext"
