#!/bin/bash
# Checks the test VM itself (tests/vm/run-in-vm.sh): the command's exit status,
# stdout and stderr come back; the requested modules and their options are
# loaded and vcan interfaces are up; VM_RW writes reach the host and other
# writes do not; a module that cannot load gives 125 with the reason;
# VM_INIT=systemd boots systemd as PID 1.
# Skips (77) when the VM cannot run here.
#   runner_test.sh RUN_IN_VM_SH
vm=$1
why=$("$vm" --check) || { echo "SKIP: $why (run $vm --setup once, as root)"; exit 77; }
fails=0
check() {   # name, then a condition
  local name=$1; shift
  if "$@"; then echo "ok: $name"; else echo "FAIL: $name"; fails=$((fails + 1)); fi
}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT

VM_MODULES="vcan can-raw vivid" VM_OPTS_vivid="n_devs=1 node_types=0x1" VM_VCAN="vcan0 vcan7" \
  VM_RW="$work" GONIO_VM_PROBE=from-host "$vm" -- bash -c '
    grep -oE "^(vcan|can_raw|vivid) " /proc/modules | sort | tr -d " " | paste -sd,
    cat /sys/module/vivid/parameters/n_devs
    ip -br link | awk "/vcan/ {print \$1}" | sort | paste -sd,
    echo "$GONIO_VM_PROBE" > '"$work"'/rw.txt
    touch /usr/gonio-vm-probe && test -e /usr/gonio-vm-probe && echo overlay-writable
    echo to-stderr >&2; exit 3' > "$work/out" 2> "$work/err"
rc=$?
check "exit status 3 comes back (got $rc)" [ "$rc" = 3 ]
check "modules vcan, can_raw, vivid loaded" [ "$(sed -n 1p "$work/out")" = "can_raw,vcan,vivid" ]
check "vivid got its option n_devs=1" [ "$(sed -n 2p "$work/out")" = 1 ]
check "vcan0 and vcan7 up" [ "$(sed -n 3p "$work/out")" = "vcan0,vcan7" ]
check "stderr comes back" grep -qx to-stderr "$work/err"
check "VM_RW write reaches the host, with the caller's environment" \
  [ "$(cat "$work/rw.txt" 2> /dev/null)" = from-host ]
check "the overlay is writable inside" grep -qx overlay-writable "$work/out"
check "writes outside VM_RW do not reach the host" [ ! -e /usr/gonio-vm-probe ]

VM_MODULES="vcan no_such_module" "$vm" -- true > "$work/out" 2> "$work/err"
rc=$?
check "a module that cannot load gives 125 (got $rc)" [ "$rc" = 125 ]
check "... and names it" grep -q "modprobe no_such_module" "$work/err"
VM_INIT=systemd "$vm" -- sh -c 'cat /proc/1/comm; systemctl is-active basic.target; exit 4' \
  > "$work/out" 2> "$work/err"
rc=$?
check "VM_INIT=systemd: exit status 4 comes back (got $rc)" [ "$rc" = 4 ]
check "VM_INIT=systemd: PID 1 is systemd, basic.target active" \
  [ "$(paste -sd, "$work/out")" = "systemd,active" ]
[ "$fails" = 0 ]
