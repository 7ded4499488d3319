// Speed of the measurement chain on one core (Google Benchmark):
//   angle from points (Algorithm 1), full measurement of a rendered image
//   (corner detection + Algorithm 1) at 640x480 and 1280x960, axis
//   calibration with m = 16 views.
//   build/bin/speed [--benchmark_filter=...]   (one core: cv::setNumThreads(1))
// Images are rendered once per benchmark (outside the timed loop) from the
// "dong" placement with blur 0.8 px and noise 2 grey levels.
#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>
#include <random>

#include "gonio/base/units.h"
#include "gonio/cli/scenes.h"
#include "gonio/vision/angle_estimator.h"
#include "gonio/vision/axis_calibration.h"
#include "gonio/vision/corner_detect.h"
#include "gonio/vision/frame_measurer.h"
#include "gonio/vision/render.h"

using namespace gonio;
using namespace gonio::vision;

namespace {

using gonio::base::kDeg;

AxisCalibration scene(int width, int height) {
  auto s = cli::makeScene("dong", cli::nominalTarget(), "mild", width, height);
  if (!s) std::abort();
  return {s->camera, s->target, s->axis};
}

std::vector<Eigen::Vector2d> points(const AxisCalibration& c, double theta, double sigma,
                                    std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, sigma);
  std::vector<Eigen::Vector2d> uv;
  const auto T = c.axis.camFromTarget(theta);
  for (int i = 0; i < c.target.numPoints(); ++i)
    uv.push_back(project(c.camera, T * c.target.point(i)) + Eigen::Vector2d(n(rng), n(rng)));
  std::shuffle(uv.begin(), uv.end(), rng);
  return uv;
}

void BM_AngleFromPoints(benchmark::State& state) {
  AxisCalibration c = scene(640, 480);
  c.rms_px = std::sqrt(2.0) * 0.1;  // as a calibration at the frames' 0.1 px noise reports
  const FrameMeasurer est(c);
  std::mt19937_64 rng(1);
  std::vector<std::vector<Eigen::Vector2d>> frames;
  for (int k = 0; k < 64; ++k) frames.push_back(points(c, (5 + k * 1.3) * kDeg, 0.1, rng));
  size_t k = 0;
  int ok = 0;
  for (auto _ : state) {
    const AngleResult r = est.measurePoints(frames[k++ % frames.size()]);
    ok += r.ok();
    benchmark::DoNotOptimize(r.theta_rad);
  }
  state.counters["ok_fraction"] = static_cast<double>(ok) / state.iterations();
}
BENCHMARK(BM_AngleFromPoints)->Unit(benchmark::kMicrosecond);

void BM_MeasureImage(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0)), h = w * 3 / 4;
  const AxisCalibration c = scene(w, h);
  FrameMeasurerOptions fo;
  fo.tracking = false;  // full detection on every frame
  FrameMeasurer est(c, fo);
  RenderOptions ro;
  ro.blur_sigma_px = 0.8 * w / 640.0;
  ro.noise_sigma_grey = 2;
  std::vector<cv::Mat> images;
  for (int k = 0; k < 8; ++k) {
    ro.seed = k + 1;
    images.push_back(
        renderTarget(c.camera, c.target, c.axis.camFromTarget((10 + 9 * k) * kDeg), ro).image);
  }
  size_t k = 0;
  int ok = 0;
  for (auto _ : state) {
    const AngleResult r = est.measure(images[k++ % images.size()]).result;
    ok += r.ok();
    benchmark::DoNotOptimize(r.theta_rad);
  }
  state.counters["ok_fraction"] = static_cast<double>(ok) / state.iterations();
}
BENCHMARK(BM_MeasureImage)->Arg(640)->Arg(1280)->Unit(benchmark::kMillisecond);

// goniod's path: tracking from the previous answer (predict, refine the
// corners locally, refine theta, the full gate), a small turn per frame.
void BM_TrackImage(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0)), h = w * 3 / 4;
  const AxisCalibration c = scene(w, h);
  FrameMeasurer fm(c);
  RenderOptions ro;
  ro.blur_sigma_px = 0.8 * w / 640.0;
  ro.noise_sigma_grey = 2;
  std::vector<cv::Mat> images;
  for (int k = 0; k < 16; ++k) {
    ro.seed = k + 1;
    const double deg = 30 + 2 * std::sin(k * 2 * M_PI / 16);  // a closed loop of small steps
    images.push_back(renderTarget(c.camera, c.target, c.axis.camFromTarget(deg * kDeg), ro).image);
  }
  size_t k = 0;
  int ok = 0, tracked = 0;
  for (auto _ : state) {
    const FrameMeasurer::Output out = fm.measure(images[k++ % images.size()]);
    ok += out.result.ok();
    tracked += out.tracked;
    benchmark::DoNotOptimize(out.result.theta_rad);
  }
  state.counters["ok_fraction"] = static_cast<double>(ok) / state.iterations();
  state.counters["tracked_fraction"] = static_cast<double>(tracked) / state.iterations();
}
BENCHMARK(BM_TrackImage)->Arg(640)->Arg(1280)->Unit(benchmark::kMicrosecond);

void BM_DetectCornersOnly(benchmark::State& state) {
  const int w = static_cast<int>(state.range(0)), h = w * 3 / 4;
  const AxisCalibration c = scene(w, h);
  RenderOptions ro;
  ro.blur_sigma_px = 0.8 * w / 640.0;
  ro.noise_sigma_grey = 2;
  const cv::Mat img = renderTarget(c.camera, c.target, c.axis.camFromTarget(40 * kDeg), ro).image;
  for (auto _ : state) benchmark::DoNotOptimize(detectCorners(img).size());
}
BENCHMARK(BM_DetectCornersOnly)->Arg(640)->Arg(1280)->Unit(benchmark::kMillisecond);

void BM_AxisCalibration16(benchmark::State& state) {
  const bool known = state.range(0) == 1;
  const AxisCalibration c = scene(640, 480);
  std::mt19937_64 rng(3);
  std::vector<LabeledView> views;
  for (int v = 0; v <= 16; ++v) {
    const double th = v == 0 ? 0.0 : (v * 90.0 / 16) * kDeg;
    LabeledView lv;
    lv.name = "v" + std::to_string(v);
    std::normal_distribution<double> n(0, 0.1);
    const auto T = c.axis.camFromTarget(th);
    for (int i = 0; i < c.target.numPoints(); ++i) {
      lv.ids.push_back(i);
      lv.uv.push_back(project(c.camera, T * c.target.point(i)) + Eigen::Vector2d(n(rng), n(rng)));
    }
    views.push_back(lv);
  }
  AxisCalibrationOptions o;
  if (known) o.intrinsics = c.camera;
  for (auto _ : state) {
    const AxisCalibrationResult r = calibrateAxis(c.target, views, 640, 480, o);
    if (!r.ok) state.SkipWithError(r.error.c_str());
    benchmark::DoNotOptimize(r.rms_px);
  }
}
BENCHMARK(BM_AxisCalibration16)
    ->Arg(0)
    ->Arg(1)
    ->ArgName("intrinsics_known")
    ->Unit(benchmark::kMillisecond);

}  // namespace

// One core, as the goals are stated: OpenCV's own thread pool (used by the
// filters inside detectCorners and renderTarget) is switched off. "CPU" is the
// benchmark thread's CPU time, so with the pool on it would leave the workers'
// time out.
int main(int argc, char** argv) {
  cv::setNumThreads(1);
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
