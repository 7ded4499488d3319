#!/usr/bin/env bash
# The main job, end to end with the command line as a user would run it:
# simulate a rotating target (rendered images, 40 % of the test frames partly
# occluded), calibrate the axis from the calibration images, measure the test
# images, compare with the truth.
#   scripts/demo.sh [OUT_DIR]     (default build/demo; GONIO=path/to/gonio)
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
gonio="${GONIO:-$here/build/bin/gonio}"
out="${1:-$here/build/demo}"
placement="${PLACEMENT:-dong}"

if [[ ! -x "$gonio" ]]; then
  echo "demo: $gonio not found; build first (cmake -S . -B build -G Ninja && cmake --build build)" >&2
  exit 1
fi
rm -rf "$out"
mkdir -p "$out"

echo "== simulate ($placement placement): 12 calibration frames, 40 test frames, 40 % occluded"
"$gonio" simulate --out "$out" --placement "$placement" --calibration-frames 12 --frames 40 \
  --occluded-fraction 0.4 --blur 0.8 --noise 1.5 --exposure-jitter 0.2 --distortion mild \
  --seed 7 --quiet

echo "== calibrate axis from $out/calib (intrinsics estimated from the sequence)"
"$gonio" calibrate axis --target "$out/target.yaml" --images "$out/calib" --out "$out/axis.yaml" --quiet

echo "== camera model vs the truth"
"$gonio" diff "$out/axis.yaml" "$out/truth_axis.yaml"

echo "== measure $out/test"
"$gonio" measure --calibration "$out/axis.yaml" --images "$out/test" --out "$out/angles.csv" --quiet

echo "== accuracy against $out/truth.csv"
"$gonio" report --truth "$out/truth.csv" "$out/angles.csv"
