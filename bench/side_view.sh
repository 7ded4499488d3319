#!/usr/bin/env bash
# The side view of issue 6 (finding 7): a rudder seen from the side, i.e. the
# `edge-on` placement (hinge line in the image plane), a 180-deg symmetric
# 8 x 6 board, 1024x768, calibration and test frames over +-RANGE deg, for
# several calibration seeds. Per seed: `gonio simulate`, `gonio calibrate axis`
# (intrinsics from the sequence, or with INTRINSICS=views from a separate
# `calibrate intrinsics` on 15 rendered oblique views of the same camera),
# `gonio measure`, and the OpenCV-only pipeline (bench/opencv_baseline.cpp) on
# the same images. Errors are taken up to one global sign per calibration (the
# sign of an edge-on calibration is finding 1 of the issue, not this bench's).
#
#   bench/side_view.sh [BUILD_DIR] [OUT_DIR]     (defaults: build, build/side-view)
#   env: SEEDS="1 2 ... 10" BOARD="8 6" (inner corners: cols rows) RANGE=30
#        BLUR=0.9 NOISE=2 DISTORTION=mild
#        INTRINSICS=sequence|views|views-refined|truth  (views-refined: the separate views'
#        intrinsics refined in the axis bundle adjustment; truth: the true camera)
# Prints a markdown table on stdout, one row per seed.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build}"
out="${2:-$build/side-view}"
gonio="$build/bin/gonio"
baseline="$build/bin/opencv_baseline"
seeds="${SEEDS:-1 2 3 4 5 6 7 8 9 10}"
range="${RANGE:-30}"
blur="${BLUR:-0.9}"
noise="${NOISE:-2}"
distortion="${DISTORTION:-mild}"
intrinsics="${INTRINSICS:-sequence}"
read -r cols rows <<<"${BOARD:-8 6}"
size=1024x768
mkdir -p "$out"
printf 'type: checkerboard\ncols: %d\nrows: %d\nsquare_mm: 30.0\n' "$cols" "$rows" >"$out/target.yaml"

# max and RMS |error| of the ok answers, and the error at the largest |angle|,
# with the better of the two global signs.
score() {
  python3 - "$1/truth.csv" "$1/angles-$2.csv" <<'PY'
import csv, math, sys
truth = {r["frame"]: float(r["angle_deg"]) for r in csv.DictReader(open(sys.argv[1]))}
rows = [r for r in csv.DictReader(open(sys.argv[2])) if r["status"] == "ok"]
best = None
for s in (1, -1):
    e = [((s * float(r["angle_deg"]) - truth[r["frame"]] + 180) % 360 - 180) for r in rows]
    m = max(abs(x) for x in e) if e else float("nan")
    if best is None or m < best[0]: best = (m, s, e)
m, s, e = best
rms = math.sqrt(sum(x * x for x in e) / len(e)) if e else float("nan")
print(f"{len(rows)}/{len(truth)}, {m:.4f}, {rms:.4f}, {'+' if s > 0 else '-'}")
PY
}

echo "| seed | intrinsics | calib rms px | gonio: answered, max err, RMS (deg), sign | OpenCV: answered, max err, RMS (deg) |"
echo "|---|---|---|---|---|"
for seed in $seeds; do
  d="$out/seed$seed"
  # The frames depend on the seed only: rendered once, reused by the other INTRINSICS modes.
  [[ -f "$d/truth.csv" ]] || "$gonio" simulate --out "$d" --placement edge-on \
    --target "$out/target.yaml" --size "$size" --overwrite \
    --range-deg "-$range" "$range" --calibration-frames 12 --frames 40 --blur "$blur" \
    --noise "$noise" --exposure-jitter 0.3 --distortion "$distortion" --seed "$seed" \
    --quiet >/dev/null
  intr=()
  if [[ "$intrinsics" == views* ]]; then
    [[ -f "$d/views/truth.csv" ]] || "$gonio" simulate --out "$d/views" --placement oblique \
      --target "$out/target.yaml" --overwrite \
      --size "$size" --calibration-frames 15 --frames 1 --blur "$blur" --noise "$noise" \
      --exposure-jitter 0.3 --distortion "$distortion" --seed "$((seed + 100))" --quiet >/dev/null
    "$gonio" calibrate intrinsics --target "$out/target.yaml" --images "$d/views/calib" \
      --out "$d/intrinsics.yaml" --quiet >/dev/null 2>&1
    intr=(--intrinsics "$d/intrinsics.yaml")
    [[ "$intrinsics" == views-refined ]] && intr+=(--refine-intrinsics)
  elif [[ "$intrinsics" == truth ]]; then
    intr=(--intrinsics "$d/truth_axis.yaml")
  fi
  if ! log=$("$gonio" calibrate axis --target "$out/target.yaml" --images "$d/calib" "${intr[@]}" \
    --out "$d/axis-$intrinsics.yaml" --quiet 2>&1); then
    echo "| $seed | $intrinsics | calibration failed: ${log//$'\n'/ } | - | - |"
    continue
  fi
  rms=$(sed -n 's/.*rms \([0-9.]*\) px.*/\1/p' <<<"$log")
  "$gonio" measure --calibration "$d/axis-$intrinsics.yaml" --images "$d/test" \
    --out "$d/angles-$intrinsics.csv" --quiet >/dev/null
  [[ -s "$d/opencv.txt" ]] || "$baseline" "$d" >"$d/opencv.txt" 2>&1 || true
  o=$(awk '$3=="unoccluded"{printf "%d/%d, %.4f, %.4f", $5, $4, $7, $8}' "$d/opencv.txt")
  echo "| $seed | $intrinsics | $rms | $(score "$d" "$intrinsics") | ${o:-failed} |"
done
