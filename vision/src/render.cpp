#include "gonio/vision/render.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <utility>
#include <vector>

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

// The board plane seen from the camera: where a normalised ray meets it, in board units.
struct BoardPlane {
  Eigen::Vector3d r1, r2, r3;  // columns of cam_from_target's rotation
  double r1t, r2t, r3t;        // r_i . t
  double sq;                   // square, mm

  explicit BoardPlane(const Eigen::Isometry3d& cam_from_target, double square_mm) {
    const Eigen::Matrix3d R = cam_from_target.linear();
    const Eigen::Vector3d t = cam_from_target.translation();
    r1 = R.col(0);
    r2 = R.col(1);
    r3 = R.col(2);
    r3t = r3.dot(t);
    r1t = r1.dot(t);
    r2t = r2.dot(t);
    sq = square_mm;
  }
  // Camera centre in the target frame is -R^T t; its z_t is -r3.t. Printed side faces -z_t.
  bool frontFacing() const { return r3t > 0; }

  // Ray (x, y, 1) meets the board plane at lambda = r3.t / r3.n; lambda <= 0 means the
  // plane lies behind the camera along that ray (ignored: background).
  bool at(double x, double y, double* a, double* b) const {
    const double dn = r3.x() * x + r3.y() * y + r3.z();
    const double lambda = r3t / dn;
    if (!(lambda > 0) || !std::isfinite(lambda)) return false;
    *a = (lambda * (r1.x() * x + r1.y() * y + r1.z()) - r1t) / sq + 1.0;
    *b = (lambda * (r2.x() * x + r2.y() * y + r2.z()) - r2t) / sq + 1.0;
    return true;
  }
};

// Normalised undistorted rays at the pixel corners (x - 0.5, y - 0.5), x in [0, W],
// y in [0, H], row-major on a (W + 1) x (H + 1) lattice.
struct CornerRays {
  int GW = 0, GH = 0;
  std::vector<double> nx, ny;
};

CornerRays pinholeCornerRays(const CameraIntrinsics& camera) {
  CornerRays rays{camera.width + 1, camera.height + 1, {}, {}};
  const int GW = rays.GW, GH = rays.GH;
  rays.nx.resize(static_cast<size_t>(GW) * GH);
  rays.ny.resize(rays.nx.size());
  for (int y = 0; y < GH; ++y)
    for (int x = 0; x < GW; ++x) {
      rays.nx[y * GW + x] = (x - 0.5 - camera.cx) / camera.fx;
      rays.ny[y * GW + x] = (y - 0.5 - camera.cy) / camera.fy;
    }
  return rays;
}

// With distortion, exact unprojections on a 2-px lattice are bilinearly interpolated: the
// map's curvature is ~1e-3 px/px^2 for strong barrel distortion, so the interpolation error
// is ~5e-4 px, far below what the detectors resolve.
CornerRays distortedCornerRays(const CameraIntrinsics& camera) {
  CornerRays rays{camera.width + 1, camera.height + 1, {}, {}};
  const int GW = rays.GW, GH = rays.GH;
  rays.nx.resize(static_cast<size_t>(GW) * GH);
  rays.ny.resize(rays.nx.size());
  constexpr int kStep = 2;
  const int CW = camera.width / kStep + 2, CH = camera.height / kStep + 2;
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
      rays.nx[y * GW + x] = p.x();
      rays.ny[y * GW + x] = p.y();
    }
  }
  return rays;
}

CornerRays cornerRays(const CameraIntrinsics& camera) {
  return camera.hasDistortion() ? distortedCornerRays(camera) : pinholeCornerRays(camera);
}

// Board coordinates (a, b) at every pixel corner; ok = 0 where the ray misses the plane.
struct CornerBoardCoords {
  std::vector<double> a, b;
  std::vector<unsigned char> ok;
};

CornerBoardCoords boardAtCorners(const CornerRays& rays, const BoardPlane& plane) {
  CornerBoardCoords g;
  g.a.resize(rays.nx.size());
  g.b.resize(rays.nx.size());
  g.ok.resize(rays.nx.size());
  for (size_t k = 0; k < rays.nx.size(); ++k)
    g.ok[k] = plane.at(rays.nx[k], rays.ny[k], &g.a[k], &g.b[k]);
  return g;
}

// Shades pixels: each from the board coordinates at its four corners, supersampled
// only where an edge of a square or of the paper crosses it.
class PixelShader {
 public:
  PixelShader(const Target& target, const RenderOptions& options, const BoardPlane& plane,
              const CornerRays& rays, const CornerBoardCoords& g)
      : shade_{target.cols + 1.0,  target.rows + 1.0, options.margin_squares, options.black_grey,
               options.white_grey, options.back_grey, plane.frontFacing()},
        plane_(plane),
        nx_(rays.nx.data()),
        ny_(rays.ny.data()),
        ga_(g.a.data()),
        gb_(g.b.data()),
        ok_(g.ok.data()),
        gw_(rays.GW),
        S_(std::max(1, options.supersample)),
        inv_s_(1.0 / S_),
        a_lo_(-options.margin_squares),
        a_hi_(target.cols + 1.0 + options.margin_squares),
        b_lo_(a_lo_),
        b_hi_(target.rows + 1.0 + options.margin_squares) {}

  // Radiance of pixel (x, y) over the background radiance `bgv`.
  float operator()(int x, int y, double bgv) const {
    const double *ga = ga_, *gb = gb_;
    const size_t k00 = static_cast<size_t>(y) * gw_ + x, k10 = k00 + 1, k01 = k00 + gw_,
                 k11 = k01 + 1;
    const int nok = ok_[k00] + ok_[k10] + ok_[k01] + ok_[k11];
    if (nok == 0) return static_cast<float>(bgv);
    const double amin = std::min({ga[k00], ga[k10], ga[k01], ga[k11]});
    const double amax = std::max({ga[k00], ga[k10], ga[k01], ga[k11]});
    const double bmin = std::min({gb[k00], gb[k10], gb[k01], gb[k11]});
    const double bmax = std::max({gb[k00], gb[k10], gb[k01], gb[k11]});
    if (nok == 4 && (amax < a_lo_ || amin > a_hi_ || bmax < b_lo_ || bmin > b_hi_))
      return static_cast<float>(bgv);  // off the paper entirely
    // Board-unit change per pixel along u and v (mean of the two pixel edges).
    const double dau = 0.5 * ((ga[k10] - ga[k00]) + (ga[k11] - ga[k01]));
    const double dav = 0.5 * ((ga[k01] - ga[k00]) + (ga[k11] - ga[k10]));
    const double dbu = 0.5 * ((gb[k10] - gb[k00]) + (gb[k11] - gb[k01]));
    const double dbv = 0.5 * ((gb[k01] - gb[k00]) + (gb[k11] - gb[k10]));
    if (nok == 4 && noEdgeBetween(amin, amax, bmin, bmax)) {
      // No edge crosses the pixel: shade once at its centre (the filter is then exact).
      const double a = 0.25 * (ga[k00] + ga[k10] + ga[k01] + ga[k11]);
      const double b = 0.25 * (gb[k00] + gb[k10] + gb[k01] + gb[k11]);
      return static_cast<float>(
          shade_(a, b, std::abs(dau) + std::abs(dav), std::abs(dbu) + std::abs(dbv), bgv));
    }
    const double wa = (std::abs(dau) + std::abs(dav)) * inv_s_;
    const double wb = (std::abs(dbu) + std::abs(dbv)) * inv_s_;
    return static_cast<float>(supersampled(k00, wa, wb, bgv));
  }

 private:
  // True when [amin, amax] x [bmin, bmax] lies within one square and one paper cell.
  bool noEdgeBetween(double amin, double amax, double bmin, double bmax) const {
    return std::floor(amin) == std::floor(amax) && std::floor(bmin) == std::floor(bmax) &&
           std::floor(amin - a_lo_) == std::floor(amax - a_lo_) &&
           std::floor(bmin - b_lo_) == std::floor(bmax - b_lo_);
  }

  // Mean of S x S samples, each box-filtered analytically over its own 1/S x 1/S footprint
  // of widths (wa, wb); k00 is the pixel's top-left corner.
  double supersampled(size_t k00, double wa, double wb, double bgv) const {
    const double *nx = nx_, *ny = ny_;
    const size_t k10 = k00 + 1, k01 = k00 + gw_, k11 = k01 + 1;
    double sum = 0;
    for (int j = 0; j < S_; ++j) {
      const double fy = (j + 0.5) * inv_s_;
      const double lx = (1 - fy) * nx[k00] + fy * nx[k01], rx = (1 - fy) * nx[k10] + fy * nx[k11];
      const double ly = (1 - fy) * ny[k00] + fy * ny[k01], ry = (1 - fy) * ny[k10] + fy * ny[k11];
      for (int i = 0; i < S_; ++i) {
        const double fx = (i + 0.5) * inv_s_;
        double a, b;
        if (plane_.at(lx + fx * (rx - lx), ly + fx * (ry - ly), &a, &b))
          sum += shade_(a, b, wa, wb, bgv);
        else
          sum += bgv;
      }
    }
    return sum * inv_s_ * inv_s_;
  }

  Shader shade_;
  BoardPlane plane_;
  // Borrowed from the CornerRays and CornerBoardCoords given to the constructor.
  const double *nx_, *ny_, *ga_, *gb_;
  const unsigned char* ok_;
  size_t gw_;
  int S_;
  double inv_s_;
  double a_lo_, a_hi_, b_lo_, b_hi_;
};

// Scene radiance before the occluders and the camera's exposure, blur and noise.
cv::Mat sceneRadiance(const CameraIntrinsics& camera, const Target& target, const BoardPlane& plane,
                      const RenderOptions& options) {
  const int W = camera.width, H = camera.height;
  const CornerRays rays = cornerRays(camera);
  const CornerBoardCoords g = boardAtCorners(rays, plane);
  const cv::Mat bg = backgroundTexture(W, H, options.background_texture_grey, options.seed);
  const PixelShader shadePixel(target, options, plane, rays, g);
  const double bg_mean = options.background_grey;
  cv::Mat radiance(H, W, CV_32F);
  for (int y = 0; y < H; ++y) {
    float* out = radiance.ptr<float>(y);
    const float* bgrow = bg.ptr<float>(y);
    for (int x = 0; x < W; ++x) out[x] = shadePixel(x, y, bg_mean + bgrow[x]);
  }
  return radiance;
}

// Occluders: opaque, anti-aliased (8 fractional bits), in pixel space over the scene.
void drawOccluders(const std::vector<Occluder>& occluders, cv::Mat& radiance) {
  for (const Occluder& occ : occluders) {
    if (occ.polygon_px.size() < 3) continue;
    std::vector<cv::Point> pts;
    for (const auto& p : occ.polygon_px)
      pts.emplace_back(cvRound(p.x() * 256.0), cvRound(p.y() * 256.0));
    cv::Mat mask(radiance.rows, radiance.cols, CV_8U, cv::Scalar(0));
    const cv::Point* polys[1] = {pts.data()};
    const int npts[1] = {static_cast<int>(pts.size())};
    cv::fillPoly(mask, polys, npts, 1, cv::Scalar(255), cv::LINE_AA, 8);
    cv::Mat m;
    mask.convertTo(m, CV_32F, 1.0 / 255.0);
    radiance = radiance.mul(1.0 - m) + m * occ.grey;
  }
}

// The camera: exposure, optical blur, sensor noise, 8-bit quantisation.
cv::Mat exposeAndQuantise(cv::Mat radiance, const RenderOptions& options) {
  radiance *= options.exposure;
  if (options.blur_sigma_px > 0) {
    const int half = std::max(1, static_cast<int>(std::ceil(3.5 * options.blur_sigma_px)));
    cv::GaussianBlur(radiance, radiance, cv::Size(2 * half + 1, 2 * half + 1),
                     options.blur_sigma_px, options.blur_sigma_px, cv::BORDER_REFLECT);
  }
  if (options.noise_sigma_grey > 0) {
    cv::Mat noise(radiance.rows, radiance.cols, CV_32F);
    cv::RNG rng(options.seed);
    rng.fill(noise, cv::RNG::NORMAL, 0.0, options.noise_sigma_grey);
    radiance += noise;
  }
  cv::Mat image;
  radiance.convertTo(image, CV_8U);  // rounds and saturates to [0, 255]
  return image;
}

// Truth: exact projections of every target point, and which of them are visible (on the
// printed side, inside the image by a margin, under no occluder).
void projectTruth(const CameraIntrinsics& camera, const Target& target,
                  const Eigen::Isometry3d& cam_from_target, bool front,
                  const std::vector<Occluder>& occluders, RenderedFrame& frame) {
  const int W = camera.width, H = camera.height;
  const int n = target.numPoints();
  frame.truth_uv.resize(n);
  frame.visible.assign(n, false);
  std::vector<std::vector<cv::Point2f>> polys;
  for (const Occluder& occ : occluders) {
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
}

}  // namespace

RenderedFrame renderTarget(const CameraIntrinsics& camera, const Target& target,
                           const Eigen::Isometry3d& cam_from_target, const RenderOptions& options) {
  const BoardPlane plane(cam_from_target, target.square_mm);
  cv::Mat radiance = sceneRadiance(camera, target, plane, options);
  drawOccluders(options.occluders, radiance);
  RenderedFrame frame;
  frame.image = exposeAndQuantise(std::move(radiance), options);
  projectTruth(camera, target, cam_from_target, plane.frontFacing(), options.occluders, frame);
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
