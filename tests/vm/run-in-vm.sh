#!/bin/bash
# run-in-vm.sh -- run one command in a throwaway QEMU VM on Debian's stock
# kernel, for the tests that need kernel drivers this host lacks (SocketCAN
# vcan now; vivid, v4l2loopback, vimc later). See tests/vm/README.md.
#
#   tests/vm/run-in-vm.sh --setup       install qemu, fetch the kernel, build the
#                                       initramfs (as root; idempotent, cached)
#   tests/vm/run-in-vm.sh --check [MOD...]  exit 0 if the VM can run (with the
#                                       extra modules MOD built), else say why (1)
#   tests/vm/run-in-vm.sh [--] CMD ...  run CMD in the VM
#
# CMD runs as root in the current directory with the caller's exported
# environment, on the host's root filesystem (9p, read-only, under a RAM
# overlay: writes work and are thrown away). Its stdout and stderr are
# printed after the VM stops; the exit status is CMD's, 124 on timeout and
# 125 when the VM could not run CMD (the reason and the console tail go to
# stderr). Running never installs anything; only --setup does.
#
# Environment:
#   VM_MODULES="vcan can-raw"  modules to load before CMD (busybox modprobe on
#                       the VM kernel's full tree; others autoload on demand)
#   VM_OPTS_<module>="k=v ..."  options for one module, '-' in its name as '_'
#                       (e.g. VM_OPTS_vivid="n_devs=1")
#   VM_VCAN="vcan0"     vcan interfaces to create and bring up ("" for none)
#   VM_RW="dir ..."     host directories mounted read-write (results persist)
#   VM_INIT=chroot|systemd  chroot (default): CMD runs in a chroot, no init;
#                       systemd: the host's systemd boots as PID 1 to
#                       basic.target, then a unit runs CMD and powers off
#   VM_TIMEOUT=600 (s)  VM_MEM=2048 (MiB)  VM_CPUS=2
#   VM_KEEP=1           keep the job directory (console.log = the guest's log)
#   GONIO_VM_CACHE=dir  the cache (default /var/tmp/gonio-vm, about 450 MB)
#   GONIO_VM_KPKG=pkg   kernel package (default: what linux-image-amd64 depends on)
set -euo pipefail

CACHE=${GONIO_VM_CACHE:-/var/tmp/gonio-vm}
MODULES=${VM_MODULES-vcan can-raw}
VCAN=${VM_VCAN-vcan0}
TIMEOUT=${VM_TIMEOUT:-600}

die() { echo "run-in-vm: $*" >&2; exit 125; }

# ---------------------------------------------------------------- guest side
# /init of the initramfs (busybox sh). It mounts the host's root read-only with
# a tmpfs overlay on top, puts the cached kernel's module tree at /lib/modules,
# loads the modules, brings up vcan, and chroots into the overlay to run CMD
# (or, with VM_INIT=systemd, switch_roots into it and starts systemd).
# Everything it reports goes through the 9p job directory.
guest_init() {
  cat <<'EOF'
#!/bin/sh
export PATH=/bin
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev
for kv in $(cat /proc/cmdline); do case $kv in gvm_*=*) eval "${kv%%=*}=\${kv#*=}";; esac; done
say() { echo "gonio-vm: $*" > /dev/ttyS0; }
off() { sync; poweroff -f; sleep 5; }
fail() { say "FAIL: $*"; echo "$*" > /job/fail; off; }
# built into some kernels, modules in Debian's: a failed modprobe is not fatal
for m in virtio_pci 9pnet_virtio 9p overlay; do modprobe $m 2>/dev/null; done
O=trans=virtio,version=9p2000.L,msize=512000
mount -t 9p -o $O job /job || { say "cannot mount the job directory"; off; }
mount -t 9p -o ro,cache=loose,$O host /lower || fail "9p mount of the host root"
mount -t tmpfs -o mode=755 rw /rw && mkdir /rw/u /rw/w
mount -t overlay -o lowerdir=/lower,upperdir=/rw/u,workdir=/rw/w root /root || fail "overlay mount"
mount --bind /lower$gvm_cache/modules /lib/modules || fail "module tree $gvm_cache/modules"
while read -r m opts; do
  [ -n "$m" ] && { modprobe $m $opts || fail "modprobe $m $opts"; }
done < /job/modules
ip link set lo up
for v in $(cat /job/vcan); do
  { ip link add dev $v type vcan && ip link set $v up; } || fail "creating $v"
done
R=/root
i=0
for d in $(cat /job/rw); do mount -t 9p -o $O rw$i $R$d || fail "read-write mount of $d"; i=$((i+1)); done
if [ "$gvm_init" = systemd ]; then
  J=/.gonio-vm-job
  mkdir -p $R$J && mount --bind /job $R$J || fail "job directory in the new root"
  mount -t tmpfs -o mode=755,nosuid,nodev run $R/run || fail "tmpfs /run"
  cp -a /job/units/. $R/etc/systemd/system/ || fail "installing the units"
  # the kernel's module autoloading runs modprobe in the new root, which may
  # have no kmod: busybox's, on the cached kernel's tree
  k=$(uname -r)
  mkdir -p $R/lib/modules/$k $R/run/gvm && mount --bind /lib/modules/$k $R/lib/modules/$k &&
    ln -s $gvm_cache/busybox $R/run/gvm/modprobe && echo /run/gvm/modprobe > /proc/sys/kernel/modprobe ||
    fail "modprobe for the new root"
  # with a container marker systemd would ignore the kernel command line
  rm -f $R/.dockerenv $R/.containerenv
  say "starting systemd"
  mount --move /dev $R/dev && mount --move /proc $R/proc && mount --move /sys $R/sys || fail "moving /dev /proc /sys"
  exec switch_root $R /lib/systemd/systemd
fi
mount -t proc proc $R/proc; mount -t sysfs sys $R/sys; mount -t devtmpfs dev $R/dev
mkdir -p $R/dev/pts $R/dev/shm
mount -t devpts -o ptmxmode=666 devpts $R/dev/pts; mount -t tmpfs shm $R/dev/shm
cp /job/cmd.sh $R/.gonio-vm-cmd.sh || fail "copying the command"
say "running the command"
chroot $R /bin/bash /.gonio-vm-cmd.sh < /dev/null > /job/out 2> /job/err
echo $? > /job/rc.new && mv /job/rc.new /job/rc
off
EOF
}

# ---------------------------------------------------------------- setup (root)
install_qemu() {
  command -v qemu-system-x86_64 > /dev/null && return 0
  apt-get install -y --no-install-recommends qemu-system-x86 >&2 ||
    { apt-get update >&2 && apt-get install -y --no-install-recommends qemu-system-x86 >&2; } ||
    die "cannot install qemu-system-x86"
}

kernel_package() {
  local p
  p=${GONIO_VM_KPKG:-$(apt-cache depends linux-image-amd64 2> /dev/null |
    awk '/Depends: linux-image-[0-9]/ {print $2; exit}')}
  if [ -z "$p" ]; then
    apt-get update >&2
    p=$(apt-cache depends linux-image-amd64 | awk '/Depends: linux-image-[0-9]/ {print $2; exit}')
  fi
  [ -n "$p" ] || die "cannot find Debian's kernel package (linux-image-amd64)"
  echo "$p"
}

# The kernel image and its module tree, and a static busybox for the
# initramfs, unpacked from Debian packages (not installed: the host's boot
# and module directories stay untouched).
fetch_kernel() {
  local pkg new=$CACHE/new kver
  pkg=$(kernel_package)
  echo "run-in-vm: fetching $pkg and busybox-static into $CACHE (once)" >&2
  rm -rf "$new"; mkdir -p "$new/debs"; chmod 777 "$new/debs"   # apt downloads as _apt
  (cd "$new/debs" && apt-get download "$pkg" busybox-static >&2) || die "apt-get download $pkg busybox-static failed"
  dpkg-deb -x "$new"/debs/linux-image-*.deb "$new/k"
  dpkg-deb -x "$new"/debs/busybox-static_*.deb "$new/bb"
  kver=$(ls "$new/k/lib/modules")
  mv "$new/k/lib/modules" "$new/modules"
  mv "$new/k/boot/vmlinuz-$kver" "$new/vmlinuz"
  mv "$new/bb/bin/busybox" "$new/busybox"
  for d in "$new"/debs/*.deb; do dpkg-deb -f "$d" Package Version | paste -sd' '; done > "$new/versions"
  rm -rf "$new/debs" "$new/k" "$new/bb"
  # busybox's modprobe reads its own modules.dep format; kmod is not needed
  mkdir -p "$new/dm/lib" && ln -s ../../modules "$new/dm/lib/modules"
  "$new/busybox" depmod -b "$new/dm" "$kver" && rm -rf "$new/dm"
  rm -f "$CACHE/kernel"
  for f in vmlinuz modules busybox versions; do rm -rf "${CACHE:?}/$f"; mv "$new/$f" "$CACHE/"; done
  echo "$kver" > "$CACHE/kver"
  rmdir "$new"
}

# QEMU boots an uncompressed ELF vmlinux directly (PVH entry), which skips
# the guest decompressing the bzImage: about 3 s under emulation. The
# vmlinux is the xz stream inside the bzImage (as the kernel's
# scripts/extract-vmlinux finds it); without one, the bzImage is used.
pick_kernel() {
  local off
  rm -f "$CACHE/kernel" "$CACHE/vmlinux"
  off=$(LC_ALL=C grep -obUaP '\xfd7zXZ\x00' "$CACHE/vmlinuz" | head -n 1 | cut -d: -f1 || true)
  if [ -n "$off" ] && command -v xz > /dev/null; then
    tail -c +$((off + 1)) "$CACHE/vmlinuz" | xz -dc --single-stream > "$CACHE/vmlinux.new" 2> /dev/null || true
  fi
  if [ "$(head -c 4 "$CACHE/vmlinux.new" 2> /dev/null)" = $'\x7fELF' ]; then
    mv "$CACHE/vmlinux.new" "$CACHE/vmlinux"; ln -s vmlinux "$CACHE/kernel"
  else
    rm -f "$CACHE/vmlinux.new"; ln -s vmlinuz "$CACHE/kernel"
  fi
}

# The initramfs: busybox, /init, and the modules needed to mount 9p and the
# overlay (with their dependencies from modules.dep).
build_initrd() {
  local kver st m f bb=$CACHE/busybox
  kver=$(cat "$CACHE/kver"); st=$CACHE/initrd.d
  rm -rf "$st"; mkdir -p "$st"/{bin,dev,proc,sys,lower,rw,root,job,lib/modules/"$kver"}
  cp "$bb" "$st/bin/busybox"; ln -s bin "$st/sbin"
  for a in $("$bb" --list); do [ "$a" = busybox ] || ln -s busybox "$st/bin/$a"; done
  for m in virtio_pci 9pnet_virtio 9p overlay; do
    for f in $(grep -E "(^|/)$m\.ko[^:]*:" "$CACHE/modules/$kver/modules.dep" | tr -d :); do
      mkdir -p "$st/lib/modules/$kver/$(dirname "$f")"
      cp -n "$CACHE/modules/$kver/$f" "$st/lib/modules/$kver/$f"
    done
  done
  "$bb" depmod -b "$st" "$kver"
  guest_init > "$st/init"; chmod 755 "$st/init"
  (cd "$st" && find . | "$bb" cpio -o -H newc -R 0:0 2> /dev/null | gzip -1) > "$CACHE/initrd.gz.new"
  mv "$CACHE/initrd.gz.new" "$CACHE/initrd.gz"; rm -rf "$st"
  guest_init | md5sum > "$CACHE/init.md5"
}

initrd_current() {
  [ -f "$CACHE/initrd.gz" ] && [ "$(cat "$CACHE/init.md5" 2> /dev/null)" = "$(guest_init | md5sum)" ]
}

# Modules Debian's kernel does not ship (v4l2loopback, vimc): each is built
# by tests/vm/modules/<name>.sh, run as root by --setup with KVER (the cached
# kernel's release), KPKG_VERSION (its Debian version, e.g. 6.1.194-1),
# BUSYBOX and OUT (the folder for <name>.ko). It must leave OUT/<name>.ko or
# fail saying why; it runs only while OUT/<name>.ko is missing.
EXTRA_DIR=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/modules
extra_modules() {
  local f
  for f in "$EXTRA_DIR"/*.sh; do [ -f "$f" ] && basename "$f" .sh; done
}
extra_missing() {   # the extra modules (all, or those named) not built yet
  local m kver
  kver=$(cat "$CACHE/kver" 2> /dev/null) || { extra_modules; return; }
  for m in ${*:-$(extra_modules)}; do
    [ -f "$CACHE/modules/$kver/updates/$m.ko" ] || echo "$m"
  done
}
build_extra() {
  local m kver out rc=0
  kver=$(cat "$CACHE/kver"); out=$CACHE/modules/$kver/updates
  mkdir -p "$out"
  for m in $(extra_missing); do
    echo "run-in-vm: building $m for $kver (once)" >&2
    KVER=$kver BUSYBOX=$CACHE/busybox OUT=$out \
      KPKG_VERSION=$(awk '/^Package: linux-image/ {print $4}' "$CACHE/versions") \
      bash "$EXTRA_DIR/$m.sh" >&2 || { echo "run-in-vm: building $m failed" >&2; rc=1; }
  done
  mkdir -p "$CACHE/dm/lib" && ln -sfn ../../modules "$CACHE/dm/lib/modules"
  "$CACHE/busybox" depmod -b "$CACHE/dm" "$kver"; rm -rf "$CACHE/dm"
  return $rc
}

setup() {
  [ -n "$(not_ready)$(extra_missing)" ] || { cat "$CACHE/versions"; return 0; }
  [ "$(id -u)" = 0 ] || die "--setup needs root: $(not_ready)$(extra_missing)"
  mkdir -p "$CACHE"
  exec 9> "$CACHE/lock"; flock 9
  install_qemu
  [ -f "$CACHE/kver" ] || fetch_kernel
  [ -e "$CACHE/kernel" ] || pick_kernel
  initrd_current || build_initrd
  local rc=0
  build_extra || rc=1
  exec 9>&-
  cat "$CACHE/versions"
  return $rc
}

# Why the VM cannot run here (empty: it can).
not_ready() {
  command -v qemu-system-x86_64 > /dev/null || { echo "qemu-system-x86_64 is not installed"; return; }
  [ -f "$CACHE/kver" ] && [ -e "$CACHE/kernel" ] || { echo "no VM kernel in $CACHE"; return; }
  initrd_current || echo "the initramfs in $CACHE is missing or older than this script"
}

# ---------------------------------------------------------------- one run
write_job() {   # $1 = job dir, then CMD
  local job=$1 m v i=0; shift
  {
    echo '#!/bin/bash'
    export -p | grep -vE '^declare -[a-zA-Z]*r|^declare -x (SHLVL|PWD|OLDPWD|_)=' || true
    printf 'cd -- %q || exit 125\nexec' "$PWD"; printf ' %q' "$@"; echo
  } > "$job/cmd.sh"
  : > "$job/modules"
  for m in $MODULES; do
    v=VM_OPTS_${m//-/_}
    echo "$m ${!v:-}" >> "$job/modules"
  done
  echo "$VCAN" > "$job/vcan"
  : > "$job/rw"
  for d in ${VM_RW:-}; do
    d=$(realpath "$d"); [ -d "$d" ] || die "VM_RW: $d is not a directory"
    echo "$d" >> "$job/rw"
    RW_ARGS+=(-virtfs "local,path=$d,mount_tag=rw$i,security_model=none,multidevs=remap")
    i=$((i + 1))
  done
}

# VM_INIT=systemd: units that make the guest's systemd run CMD once
# basic.target is up, then power off. Gettys, first-boot and timers only cost
# time headless; emergency/rescue mode would wait on the console for a login,
# so they report the failure and power off instead.
write_units() {   # $1 = job dir
  local u=$1/units J=/.gonio-vm-job m
  mkdir -p "$u/systemd-tmpfiles-setup.service.d"
  ln -s gvm.target "$u/default.target"
  printf '[Unit]\nDescription=gonio test VM: basic system + the command\nWants=basic.target gvm-cmd.service\nAfter=basic.target\n' > "$u/gvm.target"
  cat > "$u/gvm-cmd.service" <<EOF
[Unit]
Description=gonio test VM: the command
After=basic.target

[Service]
Type=exec
ExecStart=/bin/sh -c 'bash $J/cmd.sh < /dev/null > $J/out 2> $J/err; echo \$? > $J/rc.new; mv $J/rc.new $J/rc; systemctl poweroff -ff'
TimeoutStartSec=infinity
EOF
  for m in emergency rescue; do
    cat > "$u/$m.service" <<EOF
[Unit]
Description=gonio test VM: boot failed ($m mode)
DefaultDependencies=no

[Service]
Type=oneshot
ExecStart=/bin/sh -c 'echo "systemd fell into $m mode" > $J/fail; journalctl -b --no-pager | tail -n 30 > /dev/ttyS0; systemctl poweroff -ff'
EOF
  done
  # --remove would empty /tmp at boot, through the VM_RW mounts into the host
  printf '[Service]\nExecStart=\nExecStart=systemd-tmpfiles --create --boot --exclude-prefix=/dev\n' \
    > "$u/systemd-tmpfiles-setup.service.d/gvm.conf"
  for m in getty.target serial-getty@.service getty@.service timers.target \
      systemd-firstboot.service systemd-timesyncd.service systemd-pstore.service; do
    ln -s /dev/null "$u/$m"
  done
}

# Software emulation (TCG): a stock kernel does not run on this machine's
# nested /dev/kvm, so KVM is not tried.
boot() {   # $1 = job dir
  timeout -k 5 "$TIMEOUT" qemu-system-x86_64 -accel tcg,thread=multi -cpu max \
    -smp "${VM_CPUS:-2}" -m "${VM_MEM:-2048}" \
    -nodefaults -no-user-config -display none -no-reboot \
    -kernel "$CACHE/kernel" -initrd "$CACHE/initrd.gz" \
    -append "console=ttyS0 quiet loglevel=4 panic=-1 gvm_cache=$CACHE $APPEND" \
    -serial "file:$1/console.log" \
    -virtfs local,path=/,mount_tag=host,security_model=none,readonly=on,multidevs=remap \
    -virtfs "local,path=$1,mount_tag=job,security_model=none,multidevs=remap" \
    "${RW_ARGS[@]}" < /dev/null > "$1/qemu.log" 2>&1
}

run() {
  local rc=0 why
  why=$(not_ready)
  [ -z "$why" ] || die "$why (run tests/vm/run-in-vm.sh --setup once, as root)"
  case "$CACHE$PWD${TMPDIR:-/tmp}" in *[[:space:]]*) die "paths with spaces are not supported";; esac
  JOB=$(mktemp -d "${TMPDIR:-/tmp}/gonio-vm.XXXXXX")
  [ "${VM_KEEP:-0}" = 1 ] && echo "run-in-vm: job directory $JOB" >&2 || trap 'rm -rf "$JOB"' EXIT
  local job=$JOB
  RW_ARGS=() APPEND=
  write_job "$job" "$@"
  case ${VM_INIT:-chroot} in
    chroot) ;;
    systemd)
      [ -x /lib/systemd/systemd ] || die "VM_INIT=systemd needs systemd on the host"
      write_units "$job"
      APPEND="gvm_init=systemd systemd.show_status=error systemd.condition-first-boot=0" ;;
    *) die "VM_INIT must be chroot or systemd" ;;
  esac
  boot "$job" || rc=$?
  [ -f "$job/out" ] && cat "$job/out"
  [ -f "$job/err" ] && cat "$job/err" >&2
  [ -f "$job/rc" ] && return "$(cat "$job/rc")"
  if [ -f "$job/fail" ]; then
    echo "run-in-vm: the VM could not run the command: $(cat "$job/fail")" >&2
  elif [ "$rc" = 124 ]; then
    echo "run-in-vm: timed out after ${TIMEOUT}s" >&2; return 124
  else
    echo "run-in-vm: the VM stopped without an exit code (qemu exit $rc)" >&2; cat "$job/qemu.log" >&2
  fi
  tail -n 20 "$job/console.log" >&2 || true
  return 125
}

case ${1:-} in
  --setup) setup ;;
  --check)
    shift; why=$(not_ready)
    [ -n "$why" ] || [ $# = 0 ] || why=$(m=$(extra_missing "$@"); [ -z "$m" ] || echo "module not built:" $m)
    [ -z "$why" ] || { echo "$why"; exit 1; } ;;
  --) shift; [ $# -gt 0 ] || die "no command given"; run "$@" ;;
  "" | -*) die "usage: $0 --setup | --check [MODULE...] | [--] COMMAND [ARGS...]" ;;
  *) run "$@" ;;
esac
