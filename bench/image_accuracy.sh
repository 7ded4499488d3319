#!/usr/bin/env bash
# Image-level accuracy, end to end with the command line as a user would run
# it: `gonio simulate` renders a calibration sequence and test frames (40 % of
# them partly occluded), `gonio calibrate axis` calibrates from the images
# (intrinsics estimated from the sequence), `gonio measure` measures the test
# frames, `gonio report` compares with the truth. Beside each row, the
# OpenCV-only pipeline (findChessboardCornersSB + calibrateCamera + solvePnP +
# relative rotation, bench/opencv_baseline.cpp) on the same images.
#
# Then the time per test frame, in the same run: `gonio measure` as a whole
# process (decode included) at --jobs 1 and at its default (every core; the
# two ANGLES.csv must be identical), best of REPEATS runs, against the
# OpenCV-only pipeline's test stage (imread + findChessboardCornersSB +
# solvePnP, one process, OpenCV's default threads) with SB's flags of the
# accuracy table (EXHAUSTIVE | ACCURACY) and with no flags (SB's fastest).
#
#   bench/image_accuracy.sh [BUILD_DIR] [OUT_DIR]      (defaults: build, build/bench-images)
#   ROWS=REGEX   only the rows whose folder name matches (e.g. 'dong-b0.9-n2-strong-640|1280')
#   REPEATS=N    gonio timing runs per row (default 3; the best counts)
# Prints two markdown tables on stdout.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-$here/build}"
out="${2:-$build/bench-images}"
gonio="$build/bin/gonio"
baseline="$build/bin/opencv_baseline"
frames="${FRAMES:-40}"
calib_frames="${CALIB_FRAMES:-12}"
rows_re="${ROWS:-.}"
repeats="${REPEATS:-3}"
mkdir -p "$out"

# Wall time of one command in ms (its stdout discarded).
wall_ms() {
  local t0 t1
  t0=$(date +%s%N)
  "$@" >/dev/null
  t1=$(date +%s%N)
  echo $(((t1 - t0) / 1000000))
}
# The best (smallest) wall time of `gonio measure --jobs J` over $repeats runs, ms.
measure_ms() {
  local d="$1" jobs="$2" best="" t
  for ((r = 0; r < repeats; r++)); do
    t=$(wall_ms "$gonio" measure --calibration "$d/axis.yaml" --images "$d/test" \
      --out "$d/angles_j$jobs.csv" --jobs "$jobs" --quiet)
    [[ -z "$best" || "$t" -lt "$best" ]] && best=$t
  done
  echo "$best"
}
timing=()
jobs_default=$("$gonio" measure --help | sed -n 's/.*--jobs INT=\([0-9]*\).*/\1/p')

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
  if ! [[ "$(basename "$d")" =~ $rows_re ]]; then
    seed=$((seed + 1))
    continue
  fi
  rm -rf "$d"
  mkdir -p "$d"
  "$gonio" simulate --out "$d" --placement "$placement" --calibration-frames "$calib_frames" \
    --frames "$frames" --occluded-fraction 0.4 --blur "$blur" --noise "$noise" \
    --exposure-jitter "$exposure" --distortion "$distortion" --size "$size" --seed "$seed" --quiet \
    >"$d/simulate.log"
  # A board in the plane of rotation shows one plane orientation in every view,
  # so its intrinsics cannot come from the sequence (calibrate axis refuses):
  # there the true intrinsics stand in for a separate `calibrate intrinsics`.
  intr=()
  [[ "$placement" == in-plane ]] && intr=(--intrinsics "$d/truth_axis.yaml")
  "$gonio" calibrate axis --target "$d/target.yaml" --images "$d/calib" "${intr[@]}" --out "$d/axis.yaml" \
    --quiet >"$d/calibrate.out" 2>"$d/calibrate.log" || { echo "calibration failed: $(cat "$d/calibrate.log")" >&2; continue; }
  ms_j1=$(measure_ms "$d" 1)
  ms_jn=$(measure_ms "$d" "$jobs_default")
  cmp -s "$d/angles_j1.csv" "$d/angles_j$jobs_default.csv" ||
    { echo "$d: --jobs 1 and --jobs $jobs_default differ" >&2; exit 1; }
  cp "$d/angles_j$jobs_default.csv" "$d/angles.csv"
  "$gonio" report --truth "$d/truth.csv" "$d/angles.csv" > "$d/report.txt"
  "$baseline" "$d" > "$d/opencv.txt" 2>&1 || true
  "$baseline" "$d" --sb-flags plain > "$d/opencv_plain.txt" 2>&1 || true
  n_test=$(ls "$d/test" | wc -l)
  o_ms=$(awk '$3=="wall_ms_per_frame"{print $5}' "$d/opencv.txt")
  p_ms=$(awk '$3=="wall_ms_per_frame"{print $5}' "$d/opencv_plain.txt")
  timing+=("$(awk -v r="$(basename "$d")" -v n="$n_test" -v j1="$ms_j1" -v jn="$ms_jn" \
    -v J="$jobs_default" -v o="${o_ms:-0}" -v p="${p_ms:-0}" 'BEGIN {
      g1 = j1 / n; gn = jn / n
      printf "| %s | %d | %.2f | %d | %.2f | %.1f | %.1f | %s | %s | %s |", r, n, g1, J, gn, o, p,
        (o > 0 ? sprintf("%.3f", gn / o) : "-"), (p > 0 ? sprintf("%.3f", gn / p) : "-"),
        (p > 0 ? sprintf("%.3f", g1 / p) : "-") }')")
  g_un=$(awk '$1=="unoccluded"{printf "%d/%d, %.4f, %.4f", $3, $2, $5, $6}' "$d/report.txt")
  g_oc=$(awk '$1=="occluded"{printf "%d/%d, %.4f, %.4f", $3, $2, $5, $6}' "$d/report.txt")
  g_wrong=$(awk '$1=="all"{print $7}' "$d/report.txt")
  o_un=$(awk '$3=="unoccluded"{printf "%d/%d, %.4f, %.4f", $5, $4, $7, $8}' "$d/opencv.txt")
  o_oc=$(awk '$3=="occluded"{printf "%d/%d", $5, $4}' "$d/opencv.txt")
  echo "| $placement | $blur | $noise | $exposure | $distortion | $size | $g_un | $g_oc | $g_wrong | ${o_un:-failed} | ${o_oc:-failed} |"
  seed=$((seed + 1))
done

echo
echo "Time per test frame (wall, ms; load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)):"
echo
echo "| run | frames | gonio --jobs 1 | gonio --jobs N: N | gonio --jobs N | OpenCV, SB EXHAUSTIVE \| ACCURACY | OpenCV, SB no flags | gonio N / OpenCV accurate | gonio N / OpenCV no flags | gonio 1 / OpenCV no flags |"
echo "|---|---|---|---|---|---|---|---|---|---|"
for t in "${timing[@]}"; do echo "$t"; done
