#include "gonio/vision/corner_detect.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <unordered_map>

namespace gonio::vision {
namespace {

constexpr int kRingSamples = 24;

cv::Mat smoothFloat(const cv::Mat& gray, double sigma) {
  cv::Mat f;
  gray.convertTo(f, CV_32F);
  if (sigma > 0) {
    const int half = std::max(1, static_cast<int>(std::ceil(3.0 * sigma)));
    cv::GaussianBlur(f, f, cv::Size(2 * half + 1, 2 * half + 1), sigma, sigma,
                     cv::BORDER_REPLICATE);
  }
  return f;
}

// Saddle response -det(H) of the smoothed image by central differences; > 0 at saddles.
inline float saddleResponse(const cv::Mat& g, int x, int y) {
  const float* r0 = g.ptr<float>(y - 1);
  const float* r1 = g.ptr<float>(y);
  const float* r2 = g.ptr<float>(y + 1);
  const float ixx = r1[x + 1] - 2 * r1[x] + r1[x - 1];
  const float iyy = r2[x] - 2 * r1[x] + r0[x];
  const float ixy = 0.25f * (r2[x + 1] - r2[x - 1] - r0[x + 1] + r0[x - 1]);
  return ixy * ixy - ixx * iyy;
}

inline bool inside(const cv::Mat& g, double x, double y, double border) {
  return x >= border && y >= border && x <= g.cols - 1 - border && y <= g.rows - 1 - border;
}

inline float bilinear(const cv::Mat& g, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  const float* a = g.ptr<float>(y0) + x0;
  const float* b = g.ptr<float>(y0 + 1) + x0;
  return (1 - fy) * ((1 - fx) * a[0] + fx * a[1]) + fy * ((1 - fx) * b[0] + fx * b[1]);
}

// The weighted least-squares fit of v = a x^2 + b xy + c y^2 + d x + e y + f over a
// (2h+1)^2 window with Gaussian weights, as a precomputed 6 x n linear map.
struct SaddleFit {
  int half = 0;
  std::vector<float> rows[6];  // coefficient k = rows[k] . v

  explicit SaddleFit(int h) : half(h) {
    const int n = (2 * h + 1) * (2 * h + 1);
    Eigen::MatrixXd A(n, 6);
    Eigen::VectorXd w(n);
    const double sw = std::max(1.0, 0.75 * h);  // weight sigma, px
    int k = 0;
    for (int y = -h; y <= h; ++y)
      for (int x = -h; x <= h; ++x, ++k) {
        A.row(k) << x * x, x * y, y * y, x, y, 1;
        w(k) = std::exp(-(x * x + y * y) / (2 * sw * sw));
      }
    const Eigen::MatrixXd AtW = A.transpose() * w.asDiagonal();
    const Eigen::MatrixXd M = (AtW * A).ldlt().solve(AtW);
    for (int r = 0; r < 6; ++r) {
      rows[r].resize(n);
      for (int c = 0; c < n; ++c) rows[r][c] = static_cast<float>(M(r, c));
    }
  }
};

const SaddleFit& saddleFit(int half) {
  // Immutable after construction; function-local statics are thread-safe to initialise.
  static const SaddleFit fits[] = {SaddleFit(1), SaddleFit(2), SaddleFit(3),
                                   SaddleFit(4), SaddleFit(5), SaddleFit(6)};
  return fits[std::clamp(half, 1, 6) - 1];
}

// Iterates the quadratic fit re-centred on the estimate until it stops moving.
// Returns false when it leaves the image, is not a saddle or wanders off by more
// than `max_move_px` from the start.
bool refineSaddle(const cv::Mat& g, const SaddleFit& fit, Eigen::Vector2d* p, double max_move_px) {
  const int h = fit.half;
  const int w = 2 * h + 1;
  const Eigen::Vector2d start = *p;
  std::vector<float> v(static_cast<size_t>(w) * w);
  for (int it = 0; it < 12; ++it) {
    if (!inside(g, p->x(), p->y(), h + 1.0)) return false;
    const int x0 = static_cast<int>(std::floor(p->x())), y0 = static_cast<int>(std::floor(p->y()));
    const float fx = static_cast<float>(p->x() - x0), fy = static_cast<float>(p->y() - y0);
    const float w00 = (1 - fx) * (1 - fy), w10 = fx * (1 - fy), w01 = (1 - fx) * fy, w11 = fx * fy;
    int k = 0;
    for (int y = -h; y <= h; ++y) {
      const float* a = g.ptr<float>(y0 + y) + x0;
      const float* b = g.ptr<float>(y0 + y + 1) + x0;
      for (int x = -h; x <= h; ++x, ++k)
        v[k] = w00 * a[x] + w10 * a[x + 1] + w01 * b[x] + w11 * b[x + 1];
    }
    double c[5] = {0, 0, 0, 0, 0};
    for (int r = 0; r < 5; ++r) {
      const float* m = fit.rows[r].data();
      float s = 0;
      for (int i = 0; i < w * w; ++i) s += m[i] * v[i];
      c[r] = s;
    }
    // Gradient of the fit at the window centre is (d, e), its Hessian [[2a, b], [b, 2c]].
    const double hxx = 2 * c[0], hxy = c[1], hyy = 2 * c[2];
    const double det = hxx * hyy - hxy * hxy;
    if (!(det < 0)) return false;
    Eigen::Vector2d step(-(hyy * c[3] - hxy * c[4]) / det, -(-hxy * c[3] + hxx * c[4]) / det);
    const double n = step.norm();
    if (n > 1.0) step /= n;  // the quadratic model holds over a pixel or so
    *p += step;
    if ((*p - start).norm() > max_move_px) return false;
    if (n < 1e-3) return true;
  }
  return true;  // 12 iterations: converged to well below the noise in practice
}

struct RingTest {
  double contrast = 0;  // mean of the bright half minus mean of the dark half
  bool ok = false;
};

// Four alternating sectors on a ring, point-symmetric (an X-corner, not an edge,
// an L- or T-junction, a blob or a line).
RingTest ringTest(const cv::Mat& g, double x, double y, double radius, double min_contrast) {
  RingTest out;
  if (!inside(g, x, y, radius + 1.0)) return out;
  std::array<float, kRingSamples> v;
  static const auto dirs = [] {
    std::array<std::array<double, 2>, kRingSamples> d{};
    for (int i = 0; i < kRingSamples; ++i)
      d[i] = {std::cos(2 * M_PI * i / kRingSamples), std::sin(2 * M_PI * i / kRingSamples)};
    return d;
  }();
  for (int i = 0; i < kRingSamples; ++i)
    v[i] = bilinear(g, x + radius * dirs[i][0], y + radius * dirs[i][1]);
  std::array<float, kRingSamples> s = v;
  std::nth_element(s.begin(), s.begin() + kRingSamples / 2, s.end());
  double lo = 0, hi = 0;
  for (int i = 0; i < kRingSamples / 2; ++i) lo += s[i];
  for (int i = kRingSamples / 2; i < kRingSamples; ++i) hi += s[i];
  out.contrast = (hi - lo) / (kRingSamples / 2);
  if (out.contrast < min_contrast) return out;
  const double mid = (hi + lo) / kRingSamples;
  // Point symmetry: opposite samples agree (an edge or L-junction has them opposite).
  double asym = 0;
  for (int i = 0; i < kRingSamples / 2; ++i) asym += std::abs(v[i] - v[i + kRingSamples / 2]);
  asym /= kRingSamples / 2;
  if (asym > 0.3 * out.contrast) return out;
  // Sign changes with hysteresis (samples near the mid level do not count).
  const double band = 0.15 * out.contrast;
  int first = 0, prev = 0, changes = 0;
  for (int i = 0; i < kRingSamples; ++i) {
    const int lab = v[i] > mid + band ? 1 : (v[i] < mid - band ? -1 : 0);
    if (lab == 0) continue;
    if (prev == 0)
      first = lab;
    else if (lab != prev)
      ++changes;
    prev = lab;
  }
  if (prev != 0 && prev != first) ++changes;
  out.ok = changes == 4;
  return out;
}

double ringRadius(const CornerDetectorOptions& o) {
  return std::clamp(0.4 * o.min_spacing_px, 2.0, 4.0);
}
// The outer ring stays inside the corner's four squares (< one spacing away along an
// edge) and far enough out to see the sectors sharply.
double outerRingRadius(const CornerDetectorOptions& o) {
  return std::clamp(0.7 * o.min_spacing_px, ringRadius(o) + 1.5, 7.0);
}

double ringCorrelation(const cv::Mat& g, double x, double y, double r1, double r2) {
  double a[kRingSamples], b[kRingSamples], ma = 0, mb = 0;
  for (int i = 0; i < kRingSamples; ++i) {
    const double c = std::cos(2 * M_PI * i / kRingSamples),
                 s = std::sin(2 * M_PI * i / kRingSamples);
    a[i] = bilinear(g, x + r1 * c, y + r1 * s);
    b[i] = bilinear(g, x + r2 * c, y + r2 * s);
    ma += a[i];
    mb += b[i];
  }
  ma /= kRingSamples;
  mb /= kRingSamples;
  double sab = 0, saa = 0, sbb = 0;
  for (int i = 0; i < kRingSamples; ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb + 1e-12);
}

// Is the refined point `p` a checkerboard X-corner? Sets *strength (ring contrast).
// Thresholds from bench/corner_accuracy.cpp and the opencv-left photos: every true
// corner of rendered views up to 70 deg oblique, 10 px squares and blur 1.3 passes
// all four tests; they remove ~2/3 of the X-like clutter (keyboards, text) of real
// scenes that the inner ring alone accepts.
bool validateCorner(const cv::Mat& g, const Eigen::Vector2d& p, const CornerDetectorOptions& o,
                    double* strength) {
  const double r1 = ringRadius(o), r2 = outerRingRadius(o);
  const RingTest inner = ringTest(g, p.x(), p.y(), r1, 0.5 * o.min_contrast);
  if (!inner.ok) return false;
  // 1. The same four sectors further out (texture rarely keeps its shape across radii).
  if (inside(g, p.x(), p.y(), r2 + 1.0)) {
    if (!ringTest(g, p.x(), p.y(), r2, 0.5 * o.min_contrast).ok) return false;
    if (ringCorrelation(g, p.x(), p.y(), r1, r2) < 0.85) return false;
  }
  // 2. Hessian at the nearest pixel: a real saddle, strong for its contrast (an ideal
  // X-corner gives sqrt(-det H) = C / (pi s^2)), not a line (one eigenvalue ~ 0).
  const int x = static_cast<int>(std::lround(p.x())), y = static_cast<int>(std::lround(p.y()));
  const float* r0 = g.ptr<float>(y - 1);
  const float* rr = g.ptr<float>(y);
  const float* rn = g.ptr<float>(y + 1);
  const double ixx = rr[x + 1] - 2 * rr[x] + rr[x - 1], iyy = rn[x] - 2 * rr[x] + r0[x];
  const double ixy = 0.25 * (rn[x + 1] - rn[x - 1] - r0[x + 1] + r0[x - 1]);
  const double neg_det = ixy * ixy - ixx * iyy;
  if (!(neg_det > 0)) return false;
  const double s2 = o.smoothing_sigma_px * o.smoothing_sigma_px + 1.0;
  if (std::sqrt(neg_det) * M_PI * s2 < 0.8 * inner.contrast) return false;
  const double tr = 0.5 * (ixx + iyy), disc = std::sqrt(tr * tr + neg_det);
  const double l1 = std::abs(tr + disc), l2 = std::abs(tr - disc);
  if (std::min(l1, l2) < 0.15 * std::max(l1, l2)) return false;
  *strength = inner.contrast;
  return true;
}

// The smallest response an X-corner of min_contrast gives after smoothing: the ideal
// X-junction of contrast C under a Gaussian of sigma s has d2I/dxdy = C / (pi s^2);
// validateCorner() wants sqrt(-det H) >= 0.8 ring contrast / (pi s^2) with a ring
// contrast >= 0.5 min_contrast, so nothing below this can pass (blur of 1 px assumed).
double responseThreshold(const CornerDetectorOptions& o) {
  const double s2 = o.smoothing_sigma_px * o.smoothing_sigma_px + 1.0;
  const double ixy = 0.8 * 0.5 * o.min_contrast / (M_PI * s2);
  return ixy * ixy;
}

// The window must stay inside the corner's own four squares: the smallest one, for
// any corner at min_spacing_px.
int refineHalfWindow(const CornerDetectorOptions& o) {
  const int by_spacing = static_cast<int>(std::floor(0.45 * o.min_spacing_px));
  return std::clamp(std::min(o.refine_half_window_px, by_spacing), 1, 6);
}
// A corner whose nearest neighbour is `nn_px` away: 0.2 nn keeps the Gaussian-weighted
// window (weight sigma 0.75 h) well inside its squares under perspective and distortion
// (bench: RMS falls ~25 % from h = 2 to h = 5 on 28-px squares, no bias appears).
int adaptiveHalfWindow(const CornerDetectorOptions& o, double nn_px) {
  const int base = refineHalfWindow(o);
  const int by_nn = static_cast<int>(std::floor(0.2 * nn_px));
  return std::clamp(std::min(o.refine_half_window_px, by_nn), base, 6);
}

// The larger window's estimate replaces the base one only if they agree this well
// (~4 sigma of their noise difference at 2-3 grey levels): a larger window that
// reaches an occluder, the image border or another object is biased, and moves.
constexpr double kMaxWindowDisagreementPx = 0.12;

// Distance from each point to its nearest other point (1e9 when alone within `reach`).
std::vector<double> nearestNeighbourDistance(const std::vector<Eigen::Vector2d>& p, double reach) {
  std::vector<double> nn(p.size(), 1e9);
  if (p.empty()) return nn;
  double x0 = 1e18, y0 = 1e18;
  for (const auto& q : p) {
    x0 = std::min(x0, q.x());
    y0 = std::min(y0, q.y());
  }
  std::unordered_map<long long, std::vector<int>> grid;
  auto key = [&](const Eigen::Vector2d& q, int dx, int dy) {
    const long long cx = static_cast<long long>((q.x() - x0) / reach) + dx;
    const long long cy = static_cast<long long>((q.y() - y0) / reach) + dy;
    return cy * 1000003LL + cx;
  };
  for (size_t k = 0; k < p.size(); ++k)
    if (std::isfinite(p[k].x()) && std::isfinite(p[k].y())) grid[key(p[k], 0, 0)].push_back(k);
  for (size_t k = 0; k < p.size(); ++k) {
    if (!std::isfinite(p[k].x()) || !std::isfinite(p[k].y())) continue;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const auto it = grid.find(key(p[k], dx, dy));
        if (it == grid.end()) continue;
        for (int j : it->second)
          if (j != static_cast<int>(k)) nn[k] = std::min(nn[k], (p[j] - p[k]).norm());
      }
  }
  return nn;
}

// Saddle response at every interior pixel of the smoothed image (0 on the border).
cv::Mat saddleResponseMap(const cv::Mat& g) {
  const int W = g.cols, H = g.rows;
  cv::Mat resp(H, W, CV_32F, cv::Scalar(0));
  for (int y = 1; y < H - 1; ++y) {
    float* r = resp.ptr<float>(y);
    for (int x = 1; x < W - 1; ++x) r[x] = saddleResponse(g, x, y);
  }
  return resp;
}

// 3 x 3 non-maximum suppression: ties go to the first pixel in raster order, so a
// plateau yields one maximum. r0, r1, r2 are the rows above, at and below x.
inline bool isLocalMaximum(const float* r0, const float* r1, const float* r2, int x) {
  const float c = r1[x];
  return !(c < r1[x - 1] || c <= r1[x + 1] || c < r0[x - 1] || c < r0[x] || c < r0[x + 1] ||
           c <= r2[x - 1] || c <= r2[x] || c <= r2[x + 1]);
}

// Cheap contrast pre-check on 8 pixels of the inner ring (most maxima are noise in flat
// regions); the full test in validateCorner needs at least 0.5 min_contrast there.
class RingPrecheck {
 public:
  RingPrecheck(double ring, double min_contrast)
      : pre_contrast_(static_cast<float>(0.4 * min_contrast)) {
    const int ri = std::max(1, static_cast<int>(std::lround(ring)));
    const int rd = std::max(1, static_cast<int>(std::lround(ring / std::sqrt(2.0))));
    const int off[8][2] = {{ri, 0},  {rd, rd},   {0, ri},  {-rd, rd},
                           {-ri, 0}, {-rd, -rd}, {0, -ri}, {rd, -rd}};
    std::copy(&off[0][0], &off[0][0] + 16, &off_[0][0]);
  }
  bool passes(const cv::Mat& g, int x, int y) const {
    float lo = 1e30f, hi = -1e30f;
    for (int k = 0; k < 8; ++k) {
      const float v = g.ptr<float>(y + off_[k][1])[x + off_[k][0]];
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    }
    return hi - lo >= pre_contrast_;
  }

 private:
  int off_[8][2];
  float pre_contrast_;
};

// Refines the maximum at (x, y) and appends it to `corners` if it validates as a corner.
// Out of line: inlined, the vector's growth path slows the scan over every pixel.
[[gnu::noinline]] void confirmCorner(const cv::Mat& g, const SaddleFit& fit,
                                     const CornerDetectorOptions& options, int x, int y,
                                     std::vector<Corner>& corners) {
  // Refine first: the ring test wants the ring centred on the corner (the integer
  // maximum can be 0.7 px off, which breaks the symmetry test at small radii).
  Eigen::Vector2d p(x, y);
  if (!refineSaddle(g, fit, &p, 1.5)) return;
  double strength = 0;
  if (!validateCorner(g, p, options, &strength)) return;
  corners.push_back({p, strength});
}

// Every local maximum of the response above the threshold that refines to a saddle
// and passes the ring validation, with its strength.
std::vector<Corner> candidateCorners(const cv::Mat& g, const cv::Mat& resp, const SaddleFit& fit,
                                     const CornerDetectorOptions& options) {
  const int W = g.cols, H = g.rows;
  const float thr = static_cast<float>(responseThreshold(options));
  const double ring = ringRadius(options);
  const int border = static_cast<int>(std::ceil(ring)) + 2;
  const RingPrecheck precheck(ring, options.min_contrast);
  std::vector<Corner> cand;
  for (int y = border; y < H - border; ++y) {
    const float* r0 = resp.ptr<float>(y - 1);
    const float* r1 = resp.ptr<float>(y);
    const float* r2 = resp.ptr<float>(y + 1);
    for (int x = border; x < W - border; ++x) {
      if (r1[x] <= thr || !isLocalMaximum(r0, r1, r2, x) || !precheck.passes(g, x, y)) continue;
      confirmCorner(g, fit, options, x, y, cand);
    }
  }
  return cand;
}

// Strongest first; drop any point within 0.4 spacing of a stronger one (plateaus, two
// maxima converging on one corner). At most max_corners; W x H is the image size.
std::vector<Corner> strongestSeparated(std::vector<Corner> cand, int W, int H,
                                       const CornerDetectorOptions& options) {
  std::sort(cand.begin(), cand.end(),
            [](const Corner& a, const Corner& b) { return a.strength > b.strength; });
  const double min_d = std::max(1.5, 0.4 * options.min_spacing_px);
  const double cell = min_d;
  const int gw = static_cast<int>(W / cell) + 1, gh = static_cast<int>(H / cell) + 1;
  std::vector<std::vector<int>> grid(static_cast<size_t>(gw) * gh);
  std::vector<Corner> out;
  for (const Corner& c : cand) {
    const int gx = static_cast<int>(c.uv.x() / cell), gy = static_cast<int>(c.uv.y() / cell);
    bool near = false;
    for (int yy = std::max(0, gy - 1); yy <= std::min(gh - 1, gy + 1) && !near; ++yy)
      for (int xx = std::max(0, gx - 1); xx <= std::min(gw - 1, gx + 1) && !near; ++xx)
        for (int k : grid[yy * gw + xx])
          if ((out[k].uv - c.uv).squaredNorm() < min_d * min_d) {
            near = true;
            break;
          }
    if (near) continue;
    grid[gy * gw + gx].push_back(static_cast<int>(out.size()));
    out.push_back(c);
    if (static_cast<int>(out.size()) >= options.max_corners) break;
  }
  return out;
}

// Second pass with each corner's own window, from the first pass's estimate (which used
// the window `first_half`).
void refineWithOwnWindows(const cv::Mat& g, int first_half, const CornerDetectorOptions& options,
                          std::vector<Corner>& corners) {
  std::vector<Eigen::Vector2d> uv;
  for (const Corner& c : corners) uv.push_back(c.uv);
  const std::vector<double> nn = nearestNeighbourDistance(uv, 32.0);
  for (size_t k = 0; k < corners.size(); ++k) {
    const int h = adaptiveHalfWindow(options, nn[k]);
    if (h == first_half) continue;
    Eigen::Vector2d p = corners[k].uv;
    if (refineSaddle(g, saddleFit(h), &p, kMaxWindowDisagreementPx)) corners[k].uv = p;
  }
}

}  // namespace

std::string CornerDetectorOptions::validate() const {
  if (!(min_spacing_px >= 3)) return "min_spacing_px must be at least 3 pixels";
  if (!(min_contrast > 0)) return "min_contrast must be a positive number of grey levels";
  if (max_corners < 1) return "max_corners must be at least 1";
  if (!(smoothing_sigma_px >= 0 && smoothing_sigma_px <= 5))
    return "smoothing_sigma_px must be between 0 and 5 pixels";
  if (refine_half_window_px < 1 || refine_half_window_px > 6)
    return "refine_half_window_px must be between 1 and 6 pixels";
  return {};
}

std::vector<Corner> detectCorners(const cv::Mat& gray, const CornerDetectorOptions& options) {
  if (gray.empty() || gray.type() != CV_8UC1 || gray.cols < 16 || gray.rows < 16) return {};
  const cv::Mat g = smoothFloat(gray, options.smoothing_sigma_px);
  const SaddleFit& fit = saddleFit(refineHalfWindow(options));
  std::vector<Corner> out = strongestSeparated(
      candidateCorners(g, saddleResponseMap(g), fit, options), g.cols, g.rows, options);
  refineWithOwnWindows(g, fit.half, options, out);
  return out;
}

std::vector<Eigen::Vector2d> refineCorners(const cv::Mat& gray,
                                           const std::vector<Eigen::Vector2d>& predicted_uv,
                                           double radius_px, std::vector<bool>* ok) {
  return refineCorners(gray, predicted_uv, radius_px, ok, CornerDetectorOptions{});
}

std::vector<Eigen::Vector2d> refineCorners(const cv::Mat& gray,
                                           const std::vector<Eigen::Vector2d>& predicted_uv,
                                           double radius_px, std::vector<bool>* ok,
                                           const CornerDetectorOptions& options) {
  std::vector<Eigen::Vector2d> out = predicted_uv;
  if (ok) ok->assign(predicted_uv.size(), false);
  if (gray.empty() || gray.type() != CV_8UC1 || predicted_uv.empty()) return out;

  // Smooth only the region the predictions cover (plus the kernel and window reach).
  const SaddleFit& fit = saddleFit(refineHalfWindow(options));
  const double ring = ringRadius(options);
  const int reach =
      static_cast<int>(std::ceil(radius_px + std::max<double>(6, outerRingRadius(options)))) + 3 +
      static_cast<int>(std::ceil(3 * options.smoothing_sigma_px));
  double x0 = 1e18, y0 = 1e18, x1 = -1e18, y1 = -1e18;
  for (const auto& p : predicted_uv) {
    if (!std::isfinite(p.x()) || !std::isfinite(p.y())) continue;
    x0 = std::min(x0, p.x());
    y0 = std::min(y0, p.y());
    x1 = std::max(x1, p.x());
    y1 = std::max(y1, p.y());
  }
  const cv::Rect roi = cv::Rect(cv::Point(static_cast<int>(std::floor(x0)) - reach,
                                          static_cast<int>(std::floor(y0)) - reach),
                                cv::Point(static_cast<int>(std::ceil(x1)) + reach + 1,
                                          static_cast<int>(std::ceil(y1)) + reach + 1)) &
                       cv::Rect(0, 0, gray.cols, gray.rows);
  if (roi.width < 8 || roi.height < 8) return out;
  const cv::Mat g = smoothFloat(gray(roi), options.smoothing_sigma_px);
  const Eigen::Vector2d off(roi.x, roi.y);
  const float thr = static_cast<float>(responseThreshold(options));
  const int r = std::max(0, static_cast<int>(std::ceil(radius_px)));

  const std::vector<double> nn = nearestNeighbourDistance(predicted_uv, 32.0);
  for (size_t k = 0; k < predicted_uv.size(); ++k) {
    const Eigen::Vector2d q = predicted_uv[k] - off;
    if (!std::isfinite(q.x()) || !inside(g, q.x(), q.y(), ring + 2)) continue;
    // Best saddle response within the radius, then the ring test and the fit from there.
    const int cx = static_cast<int>(std::lround(q.x())), cy = static_cast<int>(std::lround(q.y()));
    float best = thr;
    Eigen::Vector2d start(-1, -1);
    for (int y = std::max(1, cy - r); y <= std::min(g.rows - 2, cy + r); ++y)
      for (int x = std::max(1, cx - r); x <= std::min(g.cols - 2, cx + r); ++x) {
        if ((x - q.x()) * (x - q.x()) + (y - q.y()) * (y - q.y()) > radius_px * radius_px + 0.5)
          continue;
        const float c = saddleResponse(g, x, y);
        if (c > best) {
          best = c;
          start = {x, y};
        }
      }
    if (start.x() < 0) continue;
    Eigen::Vector2d p = start;
    if (!refineSaddle(g, fit, &p, 1.5)) continue;
    double strength = 0;
    if (!validateCorner(g, p, options, &strength)) continue;
    if ((p - q).norm() > radius_px + 0.5) continue;
    if (const int h = adaptiveHalfWindow(options, nn[k]); h != fit.half) {
      Eigen::Vector2d p2 = p;
      if (refineSaddle(g, saddleFit(h), &p2, kMaxWindowDisagreementPx)) p = p2;
    }
    out[k] = p + off;
    if (ok) (*ok)[k] = true;
  }
  return out;
}

std::optional<LabeledBoard> detectBoardLabeled(const cv::Mat& gray, const Target& target,
                                               std::string* why) {
  auto fail = [&](const std::string& msg) -> std::optional<LabeledBoard> {
    if (why) *why = msg;
    return std::nullopt;
  };
  if (const std::string e = target.validate(); !e.empty()) return fail("bad target: " + e);
  if (gray.empty() || gray.type() != CV_8UC1) return fail("image is empty or not 8-bit grey");
  const cv::Size pattern(target.cols, target.rows);
  std::vector<cv::Point2f> corners;
  // SB first (~30 ms at 640 x 480, robust to blur); the classic detector with the fast
  // check rejects a board-free image quickly and finds some boards SB misses.
  bool found = cv::findChessboardCornersSB(gray, pattern, corners, cv::CALIB_CB_NORMALIZE_IMAGE);
  if (!found)
    found = cv::findChessboardCorners(
        gray, pattern, corners,
        cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
  if (!found)
    found = cv::findChessboardCornersSB(gray, pattern, corners,
                                        cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE);
  if (!found || static_cast<int>(corners.size()) != target.numPoints())
    return fail("no checkerboard of " + std::to_string(target.cols) + " x " +
                std::to_string(target.rows) + " inner corners found");

  // Smallest spacing between grid neighbours bounds the refinement window.
  double spacing = 1e9;
  for (int r = 0; r < target.rows; ++r)
    for (int c = 0; c < target.cols; ++c) {
      const cv::Point2f p = corners[r * target.cols + c];
      if (c + 1 < target.cols)
        spacing = std::min<double>(spacing, cv::norm(corners[r * target.cols + c + 1] - p));
      if (r + 1 < target.rows)
        spacing = std::min<double>(spacing, cv::norm(corners[(r + 1) * target.cols + c] - p));
    }
  CornerDetectorOptions o;
  o.min_spacing_px = std::max(3.0, spacing);
  o.min_contrast = 6;  // the board is already found; only reject a wrong lock
  std::vector<Eigen::Vector2d> pred;
  for (const auto& p : corners) pred.emplace_back(p.x, p.y);
  std::vector<bool> ok;
  const std::vector<Eigen::Vector2d> refined = refineCorners(gray, pred, 1.5, &ok, o);
  LabeledBoard board;
  for (int id = 0; id < target.numPoints(); ++id) {
    board.ids.push_back(id);
    board.uv.push_back(ok[id] ? refined[id] : pred[id]);  // keep OpenCV's where ours fails
  }
  return board;
}

}  // namespace gonio::vision
