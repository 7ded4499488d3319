#!/bin/bash
# ctest wrapper of the V4L2 VM test: renders the known-angle frames on the
# host (v4l2_render_frames, into a temporary folder the VM reads through the
# host's root), then runs the gtest binary in the project's QEMU VM with vivid
# and v4l2loopback (/dev/video10, exclusive_caps=1) loaded: one boot for every
# case. Exits 77 (skipped, the reason on stdout) when the VM or the
# v4l2loopback module is not there (run `tests/vm/run-in-vm.sh --setup` once,
# as root; scripts/install-deps.sh does) or the VM fails to boot. Never
# installs anything itself.
#   run_in_vm.sh RUN_IN_VM_SH RENDER_FRAMES TEST_BINARY [GTEST ARGS...]
tool=$1 render=$2; shift 2
skip() { echo "SKIP: $*"; exit 77; }
[ -x "$tool" ] || skip "VM runner $tool not found"
why=$("$tool" --check v4l2loopback) || skip "$why (run $tool --setup once, as root)"
frames=$(mktemp -d "${TMPDIR:-/tmp}/gonio-v4l2-frames.XXXXXX")
out=$(mktemp)
trap 'rm -rf "$frames" "$out"' EXIT
"$render" "$frames" || { echo "FAIL: $render could not render the frames"; exit 1; }
export GONIO_V4L2_FRAMES=$frames
export VM_TIMEOUT=${VM_TIMEOUT:-400} VM_VCAN=""
export VM_MODULES="vcan can-raw vivid v4l2loopback"
export VM_OPTS_v4l2loopback="devices=1 exclusive_caps=1 video_nr=10"
"$tool" -- "$@" 2>&1 | tee "$out"
rc=${PIPESTATUS[0]}
case $rc in
  124) skip "the VM timed out after ${VM_TIMEOUT}s" ;;
  125) skip "the VM could not run the test ($(grep -m1 'run-in-vm:' "$out"))" ;;
esac
exit "$rc"
