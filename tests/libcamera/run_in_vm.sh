#!/bin/bash
# ctest wrapper: runs a libcamera test binary inside the project's QEMU VM
# with the vimc virtual camera loaded (tests/vm/run-in-vm.sh; vimc.ko is built
# by tests/vm/modules/vimc.sh at --setup). Exits 77 (skipped, reason on
# stdout) when the VM cannot run here or vimc is not built. Never installs
# anything itself.
#   run_in_vm.sh RUN_IN_VM_SH BINARY [ARGS...]     on the host
#   run_in_vm.sh --in-vm BINARY [ARGS...]          inside the VM (it runs itself)
if [ "${1:-}" = --in-vm ]; then
  shift
  # libcamera enumerates devices through libudev and takes only those udevd
  # has initialised (a database entry in /run/udev/data); the VM has no udevd,
  # so the media and V4L2 nodes get a stub entry each: "initialised at boot".
  mkdir -p /run/udev/data || exit 125
  for f in /sys/bus/media/devices/*/dev /sys/class/video4linux/*/dev; do
    [ -f "$f" ] && echo "I:1" > "/run/udev/data/c$(cat "$f")"
  done
  export GONIO_EXPECT_VIMC=1   # the test fails, not skips, if vimc is not there
  exec "$@"
fi
tool=$1; shift
skip() { echo "SKIP: $*"; exit 77; }
[ -x "$tool" ] || skip "VM runner $tool not found"
why=$("$tool" --check vimc) || skip "$why (run $tool --setup once, as root)"
# libcamera's vimc pipeline makes no camera without its IPA module
ls /usr/lib/*/libcamera/ipa_vimc.so > /dev/null 2>&1 ||
  skip "libcamera's vimc IPA module is not installed (apt-get install libcamera-ipa)"
export VM_TIMEOUT=${VM_TIMEOUT:-480} VM_MODULES=vimc VM_VCAN=
out=$(mktemp); trap 'rm -f "$out"' EXIT
"$tool" -- "$(realpath "$0")" --in-vm "$@" 2>&1 | tee "$out"
rc=${PIPESTATUS[0]}
case $rc in
  # the VM booted (--check), so a timeout is the test hanging: a failure
  124) echo "FAIL: the test did not end within VM_TIMEOUT=${VM_TIMEOUT}s"; exit 1 ;;
  125) skip "the VM could not run the test ($(grep -m1 'run-in-vm:' "$out"))" ;;
esac
exit "$rc"
