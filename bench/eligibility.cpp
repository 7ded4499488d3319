// How oblique a view can be and still be measured accurately: the error of
// the angle against Dong's eligibility ratio d_max / d_min (sec. 5.B.1), on
// rendered images of the edge-on and oblique placements over their widest
// range, with the eligibility check disabled. Chooses the default ratio.
//   build/bin/eligibility [--frames N]
#include <cstdio>
#include <cstring>
#include <map>
#include <random>
#include <string>

#include "gonio/cli/scenes.h"
#include "gonio/vision/angle_estimator.h"
#include "gonio/vision/corner_detect.h"
#include "gonio/vision/frame_measurer.h"
#include "gonio/vision/render.h"

using namespace gonio;
using namespace gonio::vision;

int main(int argc, char** argv) {
  int frames = 200;
  for (int i = 1; i < argc; ++i)
    if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) frames = std::atoi(argv[++i]);
  const double edges[] = {1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0, 8.0, 1e9};
  struct Bin {
    int n = 0, ok = 0;
    double max_err = 0, sum2 = 0, sum_sigma2 = 0;
  };
  std::map<int, Bin> bins;
  std::map<std::string, int> no_ratio;  // frames that never reached the check, by status
  int total = 0;
  std::mt19937_64 rng(5);
  for (const char* placement : {"edge-on", "oblique"}) {
    auto s = cli::makeScene(placement, cli::nominalTarget(), "mild");
    const AxisCalibration c{s->camera, s->target, s->axis};
    AngleEstimatorOptions o;
    o.eligibility_ratio = 0;  // off: we are measuring what it should be
    o.max_sigma_deg = 1;
    FrameMeasurerOptions fo;
    fo.estimator = o;
    const FrameMeasurer est(c, fo);
    std::uniform_real_distribution<double> U(-89, 89);
    for (int k = 0; k < frames; ++k) {
      const double th = U(rng);
      RenderOptions ro;
      ro.blur_sigma_px = 0.9;
      ro.noise_sigma_grey = 2;
      ro.seed = k + 1;
      const RenderedFrame f =
          renderTarget(c.camera, c.target, c.axis.camFromTarget(th * M_PI / 180), ro);
      std::vector<Eigen::Vector2d> uv;
      for (const Corner& cr : detectCorners(f.image)) uv.push_back(cr.uv);
      const AngleResult r = est.measurePoints(uv);
      ++total;
      if (r.d_ratio <= 0) {  // refused before the eligibility check: no grid ratio
        ++no_ratio[angleStatusName(r.status)];
        continue;
      }
      int b = 0;
      while (r.d_ratio > edges[b + 1]) ++b;
      Bin& bin = bins[b];
      ++bin.n;
      if (!r.ok()) continue;
      ++bin.ok;
      const double e = std::abs(wrapAngle(r.theta_rad - th * M_PI / 180)) * 180 / M_PI;
      bin.max_err = std::max(bin.max_err, e);
      bin.sum2 += e * e;
      bin.sum_sigma2 += r.sigma_rad * r.sigma_rad;
    }
  }
  std::printf(
      "| d_max / d_min | frames | answered (check off) | max err (deg) | RMS err (deg) | RMS "
      "reported sigma (deg) |\n|---|---|---|---|---|---|\n");
  for (const auto& [b, bin] : bins) {
    char range[64];
    if (edges[b + 1] > 1e8)
      std::snprintf(range, sizeof range, "> %.1f", edges[b]);
    else
      std::snprintf(range, sizeof range, "%.1f - %.1f", edges[b], edges[b + 1]);
    std::printf("| %s | %d | %d | %.4f | %.4f | %.4f |\n", range, bin.n, bin.ok, bin.max_err,
                bin.ok ? std::sqrt(bin.sum2 / bin.ok) : 0.0,
                bin.ok ? std::sqrt(bin.sum_sigma2 / bin.ok) * 180 / M_PI : 0.0);
  }
  int n_none = 0;
  std::string why;
  for (const auto& [st, n] : no_ratio) n_none += n, why += " " + st + " " + std::to_string(n);
  std::printf(
      "\n%d of %d frames refused before the eligibility check (no d_max / d_min, not in the "
      "table)%s%s\n",
      n_none, total, n_none ? ":" : "", why.c_str());
  return 0;
}
