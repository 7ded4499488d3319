#!/bin/bash
# Runs inside the test VM under systemd as PID 1 (tests/vm/run-in-vm.sh,
# VM_INIT=systemd), as root, in a throwaway RAM overlay of the host's root.
# Installs the package as a rig PC would and drives goniod through systemctl;
# writes what it saw to $W (a VM_RW folder) for test_package_vm.py to check.
# Each step logs "step NAME T" (wall clock) to $W/steps.txt; the candump
# recording is read against those times.
#   in_vm.sh W    (W holds gonio.deb, gonio-next.deb, goniod.yaml, the
#                  calibrations good/turned/corrupt.yaml and frames/;
#                  SRC_UNIT: the source tree's systemd/goniod.service)
W=$1
cd "$W" || exit 2
step() { echo "step $1 $(date +%s.%N) $(cut -d' ' -f1 /proc/uptime)" >> steps.txt; }
show() { systemctl show goniod -p "$1" --value; }
# wait_for SECONDS CONDITION...: polls every 0.5 s
wait_for() {
  local n=$(($1 * 2)); shift
  for _ in $(seq 1 "$n"); do "$@" && return 0; sleep 0.5; done
  return 1
}
is_active() { [ "$(show ActiveState)" = active ]; }
step script
# man-db's trigger rebuilds the whole man index: minutes under emulation.
# Test-only: a rig PC runs it (seconds). The overlay is thrown away.
rm -f /var/lib/man-db/auto-update
# The host's policy-rc.d (a build container's "start no services") would stop
# the postinst's restart on upgrade; a rig PC has none.
rm -f /usr/sbin/policy-rc.d
dpkg -i gonio.deb > dpkg-install.txt 2>&1; echo "dpkg-install $?" >> rc.txt
getent passwd goniod > user.txt
stat -c '%U:%G %a' /var/lib/goniod > statedir.txt 2>&1
systemctl is-enabled goniod > enabled.txt 2>&1
systemctl is-active goniod > active-after-install.txt 2>&1

# The test rig: a folder of pre-rendered frames (the VM's CPU is emulated),
# SocketCAN on vcan0, Modbus TCP on 127.0.0.1:1502.
mkdir -p /srv/gonio && cp -r frames /srv/gonio/frames
cp goniod.yaml /etc/goniod/goniod.yaml
mkdir -p /etc/goniod/calibration && cp good.yaml /etc/goniod/calibration/rudder.yaml
candump -L vcan0 > can.log &

step start
systemctl start --no-block goniod
for _ in $(seq 1 600); do   # the start's states, until active (or 300 s)
  st=$(systemctl show goniod -p ActiveState -p SubState)   # one reading of both
  a=$(sed -n 's/^ActiveState=//p' <<< "$st"); s=$(sed -n 's/^SubState=//p' <<< "$st")
  echo "$(date +%s.%N) $a $s" >> poll.txt
  [ "$a" = active ] && break
  sleep 0.5
done
step active
for p in ExecMainStartTimestampMonotonic ActiveEnterTimestampMonotonic MainPID StatusText \
         NRestarts DropInPaths FragmentPath; do
  echo "$p=$(show $p)" >> show-start.txt
done
sleep 8     # a few measurements (about one a second under emulation)
systemctl status --no-pager goniod > status.txt 2>&1
# Input registers 0-19 of axis 0 until one read has valid (19) = 1: the
# emulated daemon is stale now and then between its slow frames.
for _ in $(seq 1 20); do
  mbpoll -m tcp -p 1502 -a 1 -t 3:hex -r 1 -c 20 -1 -q 127.0.0.1 > mbpoll.txt 2>&1
  rc=$?
  grep -q '^\[20\]:.*0x0001' mbpoll.txt && break
  sleep 0.5
done
echo "mbpoll $rc" >> rc.txt

# Reload: a calibration whose zero is turned by 5 deg shifts the angles; a
# corrupt one is refused and the turned one stays.
step reload_turned
cp turned.yaml /etc/goniod/calibration/rudder.yaml
systemctl reload goniod; echo "reload-turned $?" >> rc.txt
sleep 12
step reload_corrupt
cp corrupt.yaml /etc/goniod/calibration/rudder.yaml
systemctl reload goniod; echo "reload-corrupt $?" >> rc.txt
sleep 12
step reload_done
is_active; echo "active-after-corrupt $?" >> rc.txt
cp turned.yaml /etc/goniod/calibration/rudder.yaml   # what the next start reads

systemd-analyze security --no-pager goniod > security.txt 2>&1
cmp /lib/systemd/system/goniod.service "$SRC_UNIT"; echo "unit-as-shipped $?" >> rc.txt

# Watchdog: a daemon that stops (SIGSTOP: no thread runs, no WATCHDOG=1) is
# killed by systemd after WatchdogSec and brought back by Restart=on-failure.
step watchdog
pid=$(show MainPID); echo "$pid" > pid-before-watchdog.txt
kill -STOP "$pid"
wait_for 240 sh -c '[ "$(systemctl show goniod -p NRestarts --value)" -ge 1 ]'
wait_for 240 is_active
step watchdog_done
echo "NRestarts=$(show NRestarts) MainPID=$(show MainPID) ActiveState=$(show ActiveState)" \
  > after-watchdog.txt

# Tare by the documented CAN command, so there is state to keep.
step tare
sleep 5
cansend vcan0 128#01FE
wait_for 60 grep -q tare /var/lib/goniod/rudder.state.yaml
cp /var/lib/goniod/rudder.state.yaml state-before-upgrade.yaml
echo "# edited on the rig" >> /etc/goniod/goniod.yaml
cp /etc/goniod/goniod.yaml config-before-upgrade.yaml
pid=$(show MainPID); echo "$pid" > pid-before-upgrade.txt

step upgrade
dpkg -i gonio-next.deb > dpkg-upgrade.txt 2>&1; echo "dpkg-upgrade $?" >> rc.txt
wait_for 240 is_active
step upgrade_done
show MainPID > pid-after-upgrade.txt
dpkg-query -W -f='${Version}\n' gonio > version-after-upgrade.txt
cp /etc/goniod/goniod.yaml config-after-upgrade.yaml
cp /var/lib/goniod/rudder.state.yaml state-after-upgrade.yaml 2>/dev/null

journalctl --no-pager -o short-monotonic -u goniod > journal.txt 2>&1
step purge
apt-get purge -y gonio > purge.txt 2>&1; echo "purge $?" >> rc.txt
sleep 2
ls -d /etc/goniod /var/lib/goniod /var/log/goniod > left-after-purge.txt 2>&1
pgrep -u goniod -a > procs-after-purge.txt; echo "pgrep $?" >> rc.txt
systemctl list-unit-files goniod.service > unit-after-purge.txt 2>&1
ls /etc/systemd/system/multi-user.target.wants/ >> unit-after-purge.txt 2>&1
kill %1
step end
exit 0
