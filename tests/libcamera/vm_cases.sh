#!/bin/bash
# Inside the test VM (run_in_vm.sh --in-vm, vimc loaded, udev stubs written):
# every case that needs vimc, in one boot.
#   vm_cases.sh TEST_BINARY GONIOD SOURCE_DIR
#   1. the LibcameraVimc gtest cases, but the removal;
#   2. goniod with an axis on `backend: libcamera` (vimc): it becomes ready,
#      measures every frame, and publishes no angle (colour bars hold no
#      board: a camera that streams the wrong scene gives no answer);
#   3. the removal case last: it takes the camera away (unbinds vimc.0).
bin=$1 goniod=$2 src=$3
rc=0
fail() { echo "goniod on vimc: FAIL: $*"; rc=1; }

# goniod on the vimc camera in folder $1 (its pid in $pid), until its log says
# "ready". The calibration is the shipped synthetic one with the image width
# vimc streams (636, not 640): a calibration of another size is refused per
# frame (status: calibration missing), and the frames would not be measured.
start_goniod() {
  sed 's/^image_width: 640$/image_width: 636/' "$src/config/calibration/synthetic-rudder.yaml" \
    > "$1/axis.yaml"
  cat > "$1/goniod.yaml" <<YAML
state_dir: $1/state
stale_timeout_ms: 2000
session_log: $1/session.csv
axes:
  - name: rudder
    calibration: $1/axis.yaml
    camera:
      backend: libcamera
      buffer_frames: 2
      # emulated and loaded, the VM can stall a few seconds: no reopen for that
      libcamera: {device: "platform/vimc.0 Sensor B", width: 640, height: 480, lost_after_ms: 20000}
outputs:
  can: {transport: log, log_path: $1/can.log}
  modbus: {enabled: false}
YAML
  "$goniod" --config "$1/goniod.yaml" 2> "$1/goniod.log" &
  pid=$!
  for _ in $(seq 1 600); do grep -q "ready" "$1/goniod.log" && break; sleep 0.1; done
}

goniod_on_vimc() {
  local w pid rows valid
  w=$(mktemp -d /tmp/goniod-vimc.XXXXXX)
  start_goniod "$w"
  sleep 8
  kill -TERM "$pid"; wait "$pid" || fail "goniod exited with $?"
  grep -q "ready" "$w/goniod.log" || fail "goniod never became ready"
  grep -q "camera fault" "$w/goniod.log" && fail "the camera did not start"
  # session.csv: a header, then a row per message: 'valid' 0 or 1, 'status'
  # the bits of the CAN/Modbus status (2: no board, 8: calibration missing,
  # 16: camera fault, 32: stale). An axis without an angle is stale (colour
  # bars never give one): goniod repeats its last status as a stale heartbeat,
  # with the camera fault bit while the camera is between frames; the rows of
  # measured frames are those without the stale bit.
  col() { awk -F, -v k="$1" 'NR == 1 {for (i = 1; i <= NF; i++) if ($i == k) c = i; next} {print $c}' \
    "$w/session.csv"; }
  bit() { awk -v b="$1" '{ if (int($1 / b) % 2) n++ } END { print n + 0 }'; }
  valid=$(col valid | grep -c '^1$')
  measured=$(col status | awk '{ if (int($1 / 32) % 2 == 0) print }')
  frames=$(echo "$measured" | grep -c .)
  noboard=$(echo "$measured" | bit 2) nocal=$(echo "$measured" | bit 8)
  faults=$(echo "$measured" | bit 16)
  echo "goniod on vimc: $frames frames measured: $noboard 'no board', $nocal 'calibration" \
    "missing', $faults 'camera fault'; $valid rows with an angle"
  [ "$frames" -ge 2 ] && [ "$noboard" = "$frames" ] || fail "$noboard of $frames frames 'no board'"
  [ "$valid" = 0 ] || fail "$valid angles published from colour bars"
  [ "$nocal" = 0 ] || fail "$nocal frames without a calibration"
  [ "$faults" = 0 ] || fail "$faults measured frames with a camera fault"
  [ $rc = 0 ] || col status | sort | uniq -c
  [ $rc = 0 ] || { echo "--- goniod.log"; cat "$w/goniod.log"; }
  rm -rf "$w"
}

"$bin" --gtest_filter='LibcameraVimc.*:-LibcameraVimc.RemovedCameraIsAFaultNotACrash' || rc=1
goniod_on_vimc
"$bin" --gtest_filter='LibcameraVimc.RemovedCameraIsAFaultNotACrash' || rc=1
exit $rc
