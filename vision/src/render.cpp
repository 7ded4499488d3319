#include "gonio/vision/render.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace gonio::vision {
namespace {

// Integral of the unit square wave sq(a) = +1 on [0,1), -1 on [1,2), period 2.
inline double triangleWave(double a) {
  const double m = a - 2.0 * std::floor(a * 0.5);  // [0, 2)
  return m < 1.0 ? m : 2.0 - m;
}

// The square wave box-filtered over [a - w/2, a + w/2] (exact for a box footprint).
inline double filteredSquareWave(double a, double w) {
  if (w < 1e-9) return (static_cast<long long>(std::floor(a)) & 1) ? -1.0 : 1.0;
  return (triangleWave(a + 0.5 * w) - triangleWave(a - 0.5 * w)) / w;
}

// Fraction of the box [a - w/2, a + w/2] inside [lo, hi] (hi - lo >= w assumed).
inline double filteredInterval(double a, double lo, double hi, double w) {
  const double d = std::min(a - lo, hi - a);
  if (w < 1e-9) return d >= 0 ? 1.0 : 0.0;
  return std::clamp(d / w + 0.5, 0.0, 1.0);
}

// Everything needed to shade one sample, in board units of one square: a = x/square + 1,
// b = y/square + 1, so the squares occupy a in [0, cols+1], b in [0, rows+1].
struct Shader {
  double a_hi, b_hi;          // cols + 1, rows + 1
  double margin;              // paper margin, squares
  double black, white, back;  // radiance
  bool front;

  // Radiance of the board at (a, b) box-filtered with widths (wa, wb), blended over
  // the background `bg` where the footprint leaves the paper.
  double operator()(double a, double b, double wa, double wb, double bg) const {
    const double paper = filteredInterval(a, -margin, a_hi + margin, wa) *
                         filteredInterval(b, -margin, b_hi + margin, wb);
    if (paper <= 0.0) return bg;
    double board;
    if (!front) {
      board = back;
    } else {
      const double in = filteredInterval(a, 0.0, a_hi, wa) * filteredInterval(b, 0.0, b_hi, wb);
      if (in > 0.0) {
        // +1 where black (square index sum even), -1 where white.
        const double p = filteredSquareWave(a, wa) * filteredSquareWave(b, wb);
        const double checker = 0.5 * (white + black) + 0.5 * p * (black - white);
        board = in * checker + (1.0 - in) * white;
      } else {
        board = white;
      }
    }
    return paper * board + (1.0 - paper) * bg;
  }
};

// Smooth wall texture: two octaves of bicubically upsampled uniform noise, zero mean.
cv::Mat backgroundTexture(int width, int height, double amplitude, std::uint64_t seed) {
  cv::Mat out(height, width, CV_32F, cv::Scalar(0));
  if (amplitude <= 0) return out;
  cv::RNG rng(seed * 0x9E3779B97F4A7C15ull + 0x51ED27ull);
  const int cells[2] = {24, 7};
  const double weights[2] = {0.75, 0.25};
  for (int o = 0; o < 2; ++o) {
    cv::Mat low(std::max(2, height / cells[o] + 2), std::max(2, width / cells[o] + 2), CV_32F);
    rng.fill(low, cv::RNG::UNIFORM, -1.0, 1.0);
    cv::Mat up;
    cv::resize(low, up, cv::Size(width, height), 0, 0, cv::INTER_CUBIC);
    out += up * (weights[o] * amplitude);
  }
  return out;
}

}  // namespace

RenderedFrame renderTarget(const CameraIntrinsics& camera, const Target& target,
                           const Eigen::Isometry3d& cam_from_target, const RenderOptions& options) {
  const int W = camera.width, H = camera.height;
  const int S = std::max(1, options.supersample);
  RenderedFrame frame;

  const Eigen::Matrix3d R = cam_from_target.linear();
  const Eigen::Vector3d t = cam_from_target.translation();
  const Eigen::Vector3d r1 = R.col(0), r2 = R.col(1), r3 = R.col(2);
  const double r3t = r3.dot(t), r1t = r1.dot(t), r2t = r2.dot(t);
  // Camera centre in the target frame is -R^T t; its z_t is -r3.t. Printed side faces -z_t.
  const bool front = r3t > 0;
  const double sq = target.square_mm;

  // Normalised undistorted rays at the pixel corners (x - 0.5, y - 0.5), x in [0, W],
  // y in [0, H]. With distortion, exact unprojections on a 2-px lattice are bilinearly
  // interpolated: the map's curvature is ~1e-3 px/px^2 for strong barrel distortion, so
  // the interpolation error is ~5e-4 px, far below what the detectors resolve.
  const int GW = W + 1, GH = H + 1;
  std::vector<double> nx(static_cast<size_t>(GW) * GH), ny(nx.size());
  if (!camera.hasDistortion()) {
    for (int y = 0; y < GH; ++y)
      for (int x = 0; x < GW; ++x) {
        nx[y * GW + x] = (x - 0.5 - camera.cx) / camera.fx;
        ny[y * GW + x] = (y - 0.5 - camera.cy) / camera.fy;
      }
  } else {
    constexpr int kStep = 2;
    const int CW = W / kStep + 2, CH = H / kStep + 2;
    std::vector<Eigen::Vector2d> coarse(static_cast<size_t>(CW) * CH);
    for (int j = 0; j < CH; ++j)
      for (int i = 0; i < CW; ++i)
        coarse[j * CW + i] = unprojectToNormalized(camera, {i * kStep - 0.5, j * kStep - 0.5});
    for (int y = 0; y < GH; ++y) {
      const int j = std::min(y / kStep, CH - 2);
      const double fy = (y - j * kStep) / double(kStep);
      for (int x = 0; x < GW; ++x) {
        const int i = std::min(x / kStep, CW - 2);
        const double fx = (x - i * kStep) / double(kStep);
        const Eigen::Vector2d p =
            (1 - fy) * ((1 - fx) * coarse[j * CW + i] + fx * coarse[j * CW + i + 1]) +
            fy * ((1 - fx) * coarse[(j + 1) * CW + i] + fx * coarse[(j + 1) * CW + i + 1]);
        nx[y * GW + x] = p.x();
        ny[y * GW + x] = p.y();
      }
    }
  }

  // Ray (x, y, 1) meets the board plane at lambda = r3.t / r3.n; lambda <= 0 means the
  // plane lies behind the camera along that ray (ignored: background).
  auto boardAt = [&](double x, double y, double* a, double* b) {
    const double dn = r3.x() * x + r3.y() * y + r3.z();
    const double lambda = r3t / dn;
    if (!(lambda > 0) || !std::isfinite(lambda)) return false;
    *a = (lambda * (r1.x() * x + r1.y() * y + r1.z()) - r1t) / sq + 1.0;
    *b = (lambda * (r2.x() * x + r2.y() * y + r2.z()) - r2t) / sq + 1.0;
    return true;
  };
  std::vector<double> ga(nx.size()), gb(nx.size());
  std::vector<unsigned char> gok(nx.size());
  for (size_t k = 0; k < nx.size(); ++k) gok[k] = boardAt(nx[k], ny[k], &ga[k], &gb[k]);

  const cv::Mat bg = backgroundTexture(W, H, options.background_texture_grey, options.seed);
  Shader shade{target.cols + 1.0,
               target.rows + 1.0,
               options.margin_squares,
               options.black_grey,
               options.white_grey,
               options.back_grey,
               front};
  const double bg_mean = options.background_grey;
  const double a_lo = -options.margin_squares, a_hi = target.cols + 1.0 + options.margin_squares;
  const double b_lo = a_lo, b_hi = target.rows + 1.0 + options.margin_squares;

  cv::Mat radiance(H, W, CV_32F);
  const double inv_s = 1.0 / S;
  for (int y = 0; y < H; ++y) {
    float* out = radiance.ptr<float>(y);
    const float* bgrow = bg.ptr<float>(y);
    for (int x = 0; x < W; ++x) {
      const double bgv = bg_mean + bgrow[x];
      const size_t k00 = static_cast<size_t>(y) * GW + x, k10 = k00 + 1, k01 = k00 + GW,
                   k11 = k01 + 1;
      const int nok = gok[k00] + gok[k10] + gok[k01] + gok[k11];
      if (nok == 0) {
        out[x] = static_cast<float>(bgv);
        continue;
      }
      const double amin = std::min({ga[k00], ga[k10], ga[k01], ga[k11]});
      const double amax = std::max({ga[k00], ga[k10], ga[k01], ga[k11]});
      const double bmin = std::min({gb[k00], gb[k10], gb[k01], gb[k11]});
      const double bmax = std::max({gb[k00], gb[k10], gb[k01], gb[k11]});
      if (nok == 4 && (amax < a_lo || amin > a_hi || bmax < b_lo || bmin > b_hi)) {
        out[x] = static_cast<float>(bgv);  // off the paper entirely
        continue;
      }
      // Board-unit change per pixel along u and v (mean of the two pixel edges).
      const double dau = 0.5 * ((ga[k10] - ga[k00]) + (ga[k11] - ga[k01]));
      const double dav = 0.5 * ((ga[k01] - ga[k00]) + (ga[k11] - ga[k10]));
      const double dbu = 0.5 * ((gb[k10] - gb[k00]) + (gb[k11] - gb[k01]));
      const double dbv = 0.5 * ((gb[k01] - gb[k00]) + (gb[k11] - gb[k10]));
      const bool uniform = nok == 4 && std::floor(amin) == std::floor(amax) &&
                           std::floor(bmin) == std::floor(bmax) &&
                           std::floor(amin - a_lo) == std::floor(amax - a_lo) &&
                           std::floor(bmin - b_lo) == std::floor(bmax - b_lo);
      if (uniform) {
        // No edge crosses the pixel: shade once at its centre (the filter is then exact).
        const double a = 0.25 * (ga[k00] + ga[k10] + ga[k01] + ga[k11]);
        const double b = 0.25 * (gb[k00] + gb[k10] + gb[k01] + gb[k11]);
        out[x] = static_cast<float>(
            shade(a, b, std::abs(dau) + std::abs(dav), std::abs(dbu) + std::abs(dbv), bgv));
        continue;
      }
      // S x S samples, each box-filtered analytically over its own 1/S x 1/S footprint.
      const double wa = (std::abs(dau) + std::abs(dav)) * inv_s;
      const double wb = (std::abs(dbu) + std::abs(dbv)) * inv_s;
      double sum = 0;
      for (int j = 0; j < S; ++j) {
        const double fy = (j + 0.5) * inv_s;
        const double lx = (1 - fy) * nx[k00] + fy * nx[k01], rx = (1 - fy) * nx[k10] + fy * nx[k11];
        const double ly = (1 - fy) * ny[k00] + fy * ny[k01], ry = (1 - fy) * ny[k10] + fy * ny[k11];
        for (int i = 0; i < S; ++i) {
          const double fx = (i + 0.5) * inv_s;
          double a, b;
          if (boardAt(lx + fx * (rx - lx), ly + fx * (ry - ly), &a, &b))
            sum += shade(a, b, wa, wb, bgv);
          else
            sum += bgv;
        }
      }
      out[x] = static_cast<float>(sum * inv_s * inv_s);
    }
  }

  // Occluders: opaque, anti-aliased (8 fractional bits), in pixel space over the scene.
  for (const Occluder& occ : options.occluders) {
    if (occ.polygon_px.size() < 3) continue;
    std::vector<cv::Point> pts;
    for (const auto& p : occ.polygon_px)
      pts.emplace_back(cvRound(p.x() * 256.0), cvRound(p.y() * 256.0));
    cv::Mat mask(H, W, CV_8U, cv::Scalar(0));
    const cv::Point* polys[1] = {pts.data()};
    const int npts[1] = {static_cast<int>(pts.size())};
    cv::fillPoly(mask, polys, npts, 1, cv::Scalar(255), cv::LINE_AA, 8);
    cv::Mat m;
    mask.convertTo(m, CV_32F, 1.0 / 255.0);
    radiance = radiance.mul(1.0 - m) + m * occ.grey;
  }

  radiance *= options.exposure;
  if (options.blur_sigma_px > 0) {
    const int half = std::max(1, static_cast<int>(std::ceil(3.5 * options.blur_sigma_px)));
    cv::GaussianBlur(radiance, radiance, cv::Size(2 * half + 1, 2 * half + 1),
                     options.blur_sigma_px, options.blur_sigma_px, cv::BORDER_REFLECT);
  }
  if (options.noise_sigma_grey > 0) {
    cv::Mat noise(H, W, CV_32F);
    cv::RNG rng(options.seed);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, options.noise_sigma_grey);
    radiance += noise;
  }
  radiance.convertTo(frame.image, CV_8U);  // rounds and saturates to [0, 255]

  // Truth: exact projections, visibility.
  const int n = target.numPoints();
  frame.truth_uv.resize(n);
  frame.visible.assign(n, false);
  std::vector<std::vector<cv::Point2f>> polys;
  for (const Occluder& occ : options.occluders) {
    if (occ.polygon_px.size() < 3) continue;
    polys.emplace_back();
    for (const auto& p : occ.polygon_px) polys.back().emplace_back(p.x(), p.y());
  }
  constexpr double kEdgeMargin = 2.0;
  for (int id = 0; id < n; ++id) {
    const Eigen::Vector3d X = cam_from_target * target.point(id);
    frame.truth_uv[id] = project(camera, X);
    if (!front || X.z() <= 0) continue;
    const Eigen::Vector2d& uv = frame.truth_uv[id];
    if (!(uv.x() >= kEdgeMargin && uv.x() <= W - 1 - kEdgeMargin && uv.y() >= kEdgeMargin &&
          uv.y() <= H - 1 - kEdgeMargin))
      continue;
    bool hidden = false;
    for (const auto& poly : polys)
      if (cv::pointPolygonTest(poly, cv::Point2f(uv.x(), uv.y()), false) >= 0) hidden = true;
    frame.visible[id] = !hidden;
  }
  return frame;
}

Occluder randomOccluder(const std::vector<Eigen::Vector2d>& board_uv, double fraction,
                        std::uint64_t seed) {
  Occluder occ;
  if (board_uv.empty() || fraction <= 0) return occ;
  cv::RNG rng(seed * 0xD1B54A32D192ED03ull + 0x2545F491ull);
  std::vector<cv::Point2f> pts;
  for (const auto& p : board_uv) pts.emplace_back(p.x(), p.y());
  std::vector<cv::Point2f> hull;
  cv::convexHull(pts, hull);
  const double board_area = std::max(1.0, cv::contourArea(hull));

  // A star-shaped blob (a hand, a clamp) centred on a random board point.
  const Eigen::Vector2d c = board_uv[rng.uniform(0, static_cast<int>(board_uv.size()))];
  const int nv = rng.uniform(7, 13);
  std::vector<Eigen::Vector2d> unit;
  const double phase = rng.uniform(0.0, 2 * M_PI);
  for (int i = 0; i < nv; ++i) {
    const double ang = phase + 2 * M_PI * (i + rng.uniform(-0.3, 0.3)) / nv;
    const double r = rng.uniform(0.6, 1.4);
    unit.emplace_back(r * std::cos(ang), r * std::sin(ang) * rng.uniform(0.6, 1.0));
  }
  double unit_area = 0;  // shoelace
  for (int i = 0; i < nv; ++i) {
    const auto& p = unit[i];
    const auto& q = unit[(i + 1) % nv];
    unit_area += 0.5 * (p.x() * q.y() - q.x() * p.y());
  }
  const double scale = std::sqrt(fraction * board_area / std::max(1e-9, std::abs(unit_area)));
  for (const auto& u : unit) occ.polygon_px.push_back(c + scale * u);
  occ.grey = rng.uniform(40.0, 180.0);
  return occ;
}

}  // namespace gonio::vision
