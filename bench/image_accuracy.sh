#!/usr/bin/env bash
# Image-level accuracy, end to end with the command line as a user would run
# it: `gonio simulate` renders a calibration sequence and test frames (40 % of
# them partly occluded), `gonio calibrate axis` calibrates from the images
# (intrinsics estimated from the sequence), `gonio measure` measures the test
# frames, `gonio report` compares with the truth. Beside each row, the
# OpenCV-only pipeline (findChessboardCornersSB + calibrateCamera + solvePnP +
# relative rotation, bench/opencv_baseline.cpp) on the same images.
#
#   bench/image_accuracy.sh [BUILD_DIR] [OUT_DIR]      (defaults: build, build/bench-images)
# Prints a markdown table on stdout.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build}"
out="${2:-$build/bench-images}"
gonio="$build/bin/gonio"
baseline="$build/bin/opencv_baseline"
frames="${FRAMES:-40}"
calib_frames="${CALIB_FRAMES:-12}"
mkdir -p "$out"

# placement blur noise exposure-jitter distortion size
configs=(
  "dong 0.5 1 0.2 mild 640x480"
  "dong 0.9 2 0.3 strong 640x480"
  "dong 1.3 3 0.3 mild 640x480"
  "oblique 0.5 1 0.2 mild 640x480"
  "oblique 0.9 2 0.3 strong 640x480"
  "oblique 1.3 3 0.3 mild 640x480"
  "in-plane 0.5 1 0.2 mild 640x480"
  "in-plane 0.9 2 0.3 strong 640x480"
  "in-plane 1.3 3 0.3 mild 640x480"
  "edge-on 0.9 2 0.3 mild 640x480"
  "dong 0.9 2 0.3 mild 1280x960"
)

echo "| placement | blur px | noise grey | exposure +- | distortion | size | gonio unoccluded: answered, max err, RMS (deg) | gonio occluded: answered, max err, RMS (deg) | gonio ok but > 0.5 deg off | OpenCV unoccluded: answered, max err, RMS (deg) | OpenCV occluded: answered |"
echo "|---|---|---|---|---|---|---|---|---|---|---|"
seed=1
for c in "${configs[@]}"; do
  read -r placement blur noise exposure distortion size <<<"$c"
  d="$out/$placement-b$blur-n$noise-$distortion-$size"
  rm -rf "$d"
  "$gonio" simulate --out "$d" --placement "$placement" --calibration-frames "$calib_frames" \
    --frames "$frames" --occluded-fraction 0.4 --blur "$blur" --noise "$noise" \
    --exposure-jitter "$exposure" --distortion "$distortion" --size "$size" --seed "$seed" --quiet
  # A board in the plane of rotation shows one plane orientation in every view,
  # so its intrinsics cannot come from the sequence (calibrate axis refuses):
  # there the true intrinsics stand in for a separate `calibrate intrinsics`.
  intr=()
  [[ "$placement" == in-plane ]] && intr=(--intrinsics "$d/truth_axis.yaml")
  "$gonio" calibrate axis --target "$d/target.yaml" --images "$d/calib" "${intr[@]}" --out "$d/axis.yaml" \
    --quiet 2>"$d/calibrate.log" || { echo "calibration failed: $(cat "$d/calibrate.log")" >&2; continue; }
  "$gonio" measure --calibration "$d/axis.yaml" --images "$d/test" --out "$d/angles.csv" --quiet
  "$gonio" report --truth "$d/truth.csv" "$d/angles.csv" > "$d/report.txt"
  "$baseline" "$d" > "$d/opencv.txt" 2>&1 || true
  g_un=$(awk '$1=="unoccluded"{printf "%d/%d, %.4f, %.4f", $3, $2, $5, $6}' "$d/report.txt")
  g_oc=$(awk '$1=="occluded"{printf "%d/%d, %.4f, %.4f", $3, $2, $5, $6}' "$d/report.txt")
  g_wrong=$(awk '$1=="all"{print $7}' "$d/report.txt")
  o_un=$(awk '$3=="unoccluded"{printf "%d/%d, %.4f, %.4f", $5, $4, $7, $8}' "$d/opencv.txt")
  o_oc=$(awk '$3=="occluded"{printf "%d/%d", $5, $4}' "$d/opencv.txt")
  echo "| $placement | $blur | $noise | $exposure | $distortion | $size | $g_un | $g_oc | $g_wrong | ${o_un:-failed} | ${o_oc:-failed} |"
  seed=$((seed + 1))
done
