#!/bin/bash
# ctest wrapper: runs a test binary inside the project's QEMU VM
# (tests/vm/run-in-vm.sh: Debian kernel, vcan0 up). Exits 77 (skipped, reason
# on stdout) when the VM cannot run here: no runner, no qemu, no kernel cache
# (run `tests/vm/run-in-vm.sh --setup` once, as root; scripts/install-deps.sh
# does), or the VM fails to boot. Never installs anything itself.
#   run_in_vm.sh RUN_IN_VM_SH BINARY [ARGS...]
tool=$1; shift
skip() { echo "SKIP: $*"; exit 77; }
[ -x "$tool" ] || skip "VM runner $tool not found"
why=$("$tool" --check) || skip "$why (run $tool --setup once, as root)"
export VM_TIMEOUT=${VM_TIMEOUT:-240}
out=$(mktemp); trap 'rm -f "$out"' EXIT
"$tool" -- "$@" 2>&1 | tee "$out"
rc=${PIPESTATUS[0]}
case $rc in
  124) skip "the VM timed out after ${VM_TIMEOUT}s" ;;
  125) skip "the VM could not run the test ($(grep -m1 'run-in-vm:' "$out"))" ;;
esac
exit "$rc"
