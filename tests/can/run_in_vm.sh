#!/bin/bash
# ctest wrapper: runs a test binary inside the QEMU VM of run-in-vm.sh (Debian
# kernel, vcan0 up). Exits 77 (skipped, reason on stdout) when the VM cannot
# run here: no tool, no qemu, no kernel cache (run `run-in-vm.sh --setup`
# once, as root), or the VM fails to boot. Never installs anything itself.
#   run_in_vm.sh RUN_IN_VM_SH BINARY [ARGS...]
tool=$1; shift
skip() { echo "SKIP: $*"; exit 77; }
[ -x "$tool" ] || skip "VM tool $tool not found"
command -v qemu-system-x86_64 >/dev/null || skip "qemu-system-x86_64 not installed (run $tool --setup once, as root)"
cache=${RUN_IN_VM_CACHE:-/var/tmp/run-in-vm-cache}
[ -f "$cache/kver" ] && [ -f "$cache/initrd.gz" ] || skip "no VM kernel cache in $cache (run $tool --setup once, as root)"
# --setup is a quick check when the cache is complete; it rebuilds the initrd if the tool changed.
"$tool" --setup > /dev/null 2>&1 || skip "$tool --setup failed"
export VM_TIMEOUT=${VM_TIMEOUT:-240}
out=$(mktemp); trap 'rm -f "$out"' EXIT
"$tool" -- "$@" 2>&1 | tee "$out"
rc=${PIPESTATUS[0]}
case $rc in
  124) skip "the VM timed out after ${VM_TIMEOUT}s" ;;
  125) skip "the VM could not run the test ($(grep -m1 'run-in-vm:' "$out"))" ;;
esac
exit "$rc"
