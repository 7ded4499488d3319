#!/usr/bin/env bash
# The main job with no hardware: goniod on config/goniod.yaml (a synthetic
# camera watching a rudder turn along a sine; CAN frames to a candump log,
# Modbus TCP on 127.0.0.1:1502), and the live angles read back over Modbus.
#   scripts/run-goniod.sh [SECONDS]     (default 15; 0 = until Ctrl-C)
# Outputs land in build/run/ (goniod-can.log, goniod-session.csv, goniod.log).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="$(cd "${BUILD:-$here/build}" && pwd)"
seconds="${1:-15}"
run="$build/run"
mkdir -p "$run"
"$build/bin/goniod" --check-config "$here/config/goniod.yaml"
cd "$run"
"$build/bin/goniod" --config "$here/config/goniod.yaml" 2> goniod.log &
pid=$!
trap 'kill -TERM $pid 2>/dev/null; wait $pid 2>/dev/null || true' EXIT
sleep 1
"$here/scripts/watch.py" --seconds "$seconds"
kill -TERM $pid
wait $pid || true
trap - EXIT
echo "goniod stopped; its log: $run/goniod.log; CAN frames: $run/goniod-can.log ($(wc -l < goniod-can.log) lines, replay with canplayer -I)"
