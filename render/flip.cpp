#include "render/flip.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <Eigen/Dense>

namespace mpsfx::render {

namespace {

constexpr double kPi = std::numbers::pi;

// Paper constants. CSF parameters (a1, b1, a2, b2) per opponent channel, fitted in the paper to Mullen's and
// Johnson & Fairchild's data; the second Gaussian of the achromatic and red-green channels has a = 0.
constexpr double kCsf[3][4] = {{1.0, 0.0047, 0.0, 1e-5}, {1.0, 0.0053, 0.0, 1e-5}, {34.1, 0.04, 13.5, 0.025}};
constexpr double kCsfMaxB = 0.04;     // the largest b over all channels sets every kernel's radius
constexpr double kQc = 0.7;           // colour-difference exponent
constexpr double kQf = 0.5;           // feature-difference exponent
constexpr double kPc = 0.4;           // colour errors below pc * cmax map to [0, pt] ...
constexpr double kPt = 0.95;          // ... the rest to (pt, 1]
constexpr double kFeatureWidth = 0.082;  // peak-to-trough (2 sigma) of the edge detector, degrees

// Linear sRGB -> CIE XYZ from the primaries' chromaticities and the D65 white point (IEC 61966-2-1).
struct ColorSpaces {
  Eigen::Matrix3d rgb_to_xyz, xyz_to_rgb;
  Eigen::Vector3d white;  // XYZ of RGB (1, 1, 1)
  ColorSpaces() {
    auto xyz_of = [](double x, double y) { return Eigen::Vector3d(x / y, 1.0, (1.0 - x - y) / y); };
    Eigen::Matrix3d prim;
    prim.col(0) = xyz_of(0.64, 0.33);
    prim.col(1) = xyz_of(0.30, 0.60);
    prim.col(2) = xyz_of(0.15, 0.06);
    const Eigen::Vector3d w = xyz_of(0.3127, 0.3290);
    const Eigen::Vector3d s = prim.colPivHouseholderQr().solve(w);
    rgb_to_xyz = prim * s.asDiagonal();
    xyz_to_rgb = rgb_to_xyz.inverse();
    white = rgb_to_xyz * Eigen::Vector3d::Ones();
  }
};

// YyCxCz (linearised CIELAB, Wandell & Zhang) from linear RGB.
Eigen::Vector3d rgb_to_ycxcz(const ColorSpaces& cs, const Eigen::Vector3d& rgb) {
  const Eigen::Vector3d n = (cs.rgb_to_xyz * rgb).cwiseQuotient(cs.white);
  return {116.0 * n.y() - 16.0, 500.0 * (n.x() - n.y()), 200.0 * (n.y() - n.z())};
}

Eigen::Vector3d ycxcz_to_rgb(const ColorSpaces& cs, const Eigen::Vector3d& c) {
  const double y = (c.x() + 16.0) / 116.0;
  const Eigen::Vector3d n(y + c.y() / 500.0, y, y - c.z() / 200.0);
  return cs.xyz_to_rgb * n.cwiseProduct(cs.white);
}

// CIE L*a*b* with the Hunt adjustment of the paper: a and b scaled by 0.01 L.
Eigen::Vector3d rgb_to_hunt_lab(const ColorSpaces& cs, const Eigen::Vector3d& rgb) {
  const Eigen::Vector3d n = (cs.rgb_to_xyz * rgb).cwiseQuotient(cs.white);
  constexpr double d = 6.0 / 29.0;
  auto f = [&](double t) { return t > d * d * d ? std::cbrt(t) : t / (3.0 * d * d) + 4.0 / 29.0; };
  const double fx = f(n.x()), fy = f(n.y()), fz = f(n.z());
  const double L = 116.0 * fy - 16.0;
  return {L, 0.01 * L * 500.0 * (fx - fy), 0.01 * L * 200.0 * (fy - fz)};
}

double hyab(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::abs(a.x() - b.x()) + std::hypot(a.y() - b.y(), a.z() - b.z());
}

// Feature detector kernels: first (edge) or second (point) derivative of a Gaussian along x, with positive weights
// scaled to sum to 1 and negative ones to -1 over the 2D kernel. Returned as the x factor (normalised) and the y
// factor (the plain Gaussian) of the separable 2D kernel.
void feature_kernels(double ppd, bool point, std::vector<float>& along, std::vector<float>& across) {
  const double sd = 0.5 * kFeatureWidth * ppd;
  const int r = static_cast<int>(std::ceil(3.0 * sd));
  std::vector<double> g(2 * r + 1), h(2 * r + 1);
  double gsum = 0.0;
  for (int i = -r; i <= r; ++i) {
    const double x = i;
    g[i + r] = std::exp(-(x * x) / (2.0 * sd * sd));
    gsum += g[i + r];
    h[i + r] = point ? (x * x / (sd * sd) - 1.0) * g[i + r] : -x * g[i + r];
  }
  double pos = 0.0, neg = 0.0;
  for (double v : h) (v > 0 ? pos : neg) += v;
  pos *= gsum;
  neg *= -gsum;
  along.resize(h.size());
  across.resize(g.size());
  for (std::size_t i = 0; i < h.size(); ++i) {
    along[i] = static_cast<float>(h[i] > 0 ? h[i] / pos : h[i] / neg);
    across[i] = static_cast<float>(g[i]);
  }
}

}  // namespace

double flip_pixels_per_degree(double distance_m, double width_m, double resolution_x) {
  return distance_m * (resolution_x / width_m) * kPi / 180.0;
}

double FlipMap::mean() const {
  double s = 0.0;
  for (float e : error) s += e;
  return error.empty() ? 0.0 : s / static_cast<double>(error.size());
}

double FlipMap::max() const {
  float m = 0.0f;
  for (float e : error) m = std::max(m, e);
  return m;
}

namespace flip_detail {

std::vector<float> filter_separable(const std::vector<float>& in, int width, int height,
                                    const std::vector<float>& kx, const std::vector<float>& ky) {
  const int rx = static_cast<int>(kx.size() - 1) / 2, ry = static_cast<int>(ky.size() - 1) / 2;
  std::vector<float> tmp(in.size()), out(in.size());
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      float s = 0.0f;
      for (int i = 0; i < static_cast<int>(kx.size()); ++i)
        s += kx[i] * in[static_cast<std::size_t>(y) * width + std::clamp(x + i - rx, 0, width - 1)];
      tmp[static_cast<std::size_t>(y) * width + x] = s;
    }
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      float s = 0.0f;
      for (int j = 0; j < static_cast<int>(ky.size()); ++j)
        s += ky[j] * tmp[static_cast<std::size_t>(std::clamp(y + j - ry, 0, height - 1)) * width + x];
      out[static_cast<std::size_t>(y) * width + x] = s;
    }
  return out;
}

std::vector<SeparableTerm> csf_kernel(int channel, double ppd) {
  const double* p = kCsf[channel];
  const int r = static_cast<int>(std::ceil(3.0 * std::sqrt(kCsfMaxB / (2.0 * kPi * kPi)) * ppd));
  const double dx = 1.0 / ppd;  // degrees per pixel
  std::vector<SeparableTerm> terms;
  double total = 0.0;
  for (int k = 0; k < 2; ++k) {
    const double a = p[2 * k], b = p[2 * k + 1];
    if (a == 0.0) continue;
    SeparableTerm t;
    t.g.resize(2 * r + 1);
    double s = 0.0;
    for (int i = -r; i <= r; ++i) {
      const double x = i * dx;
      t.g[i + r] = static_cast<float>(std::exp(-kPi * kPi * x * x / b));
      s += t.g[i + r];
    }
    const double w = a * std::sqrt(kPi / b);
    t.weight = static_cast<float>(w);
    total += w * s * s;  // this term's share of the 2D kernel's sum
    terms.push_back(std::move(t));
  }
  for (auto& t : terms) t.weight = static_cast<float>(t.weight / total);
  return terms;
}

double hunt_hyab(const float a[3], const float b[3]) {
  const ColorSpaces cs;
  return hyab(rgb_to_hunt_lab(cs, {a[0], a[1], a[2]}), rgb_to_hunt_lab(cs, {b[0], b[1], b[2]}));
}

double hunt_hyab_max() {
  const ColorSpaces cs;
  return hyab(rgb_to_hunt_lab(cs, {0, 1, 0}), rgb_to_hunt_lab(cs, {0, 0, 1}));
}

}  // namespace flip_detail

namespace {

struct Prepared {
  std::vector<float> lab[3];  // Hunt-adjusted L*a*b* after CSF filtering
  std::vector<float> edge, point;  // feature detector magnitudes
};

Prepared prepare(const ColorSpaces& cs, const DisplayImage& img, double ppd) {
  using namespace flip_detail;
  const int w = img.width, h = img.height;
  const std::size_t n = static_cast<std::size_t>(w) * h;
  std::vector<float> opp[3];
  for (auto& c : opp) c.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d lin(srgb_to_linear(img.rgb[3 * i]), srgb_to_linear(img.rgb[3 * i + 1]),
                              srgb_to_linear(img.rgb[3 * i + 2]));
    const Eigen::Vector3d c = rgb_to_ycxcz(cs, lin);
    for (int k = 0; k < 3; ++k) opp[k][i] = static_cast<float>(c[k]);
  }
  // Colour pipeline: CSF filtering per opponent channel, back to linear RGB clamped to the unit cube, then
  // Hunt-adjusted L*a*b*.
  std::vector<float> filtered[3];
  for (int k = 0; k < 3; ++k) {
    filtered[k].assign(n, 0.0f);
    for (const auto& t : csf_kernel(k, ppd)) {
      const auto part = filter_separable(opp[k], w, h, t.g, t.g);
      for (std::size_t i = 0; i < n; ++i) filtered[k][i] += t.weight * part[i];
    }
  }
  Prepared p;
  for (auto& c : p.lab) c.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector3d rgb = ycxcz_to_rgb(cs, {filtered[0][i], filtered[1][i], filtered[2][i]});
    rgb = rgb.cwiseMax(0.0).cwiseMin(1.0);
    const Eigen::Vector3d lab = rgb_to_hunt_lab(cs, rgb);
    for (int k = 0; k < 3; ++k) p.lab[k][i] = static_cast<float>(lab[k]);
  }
  // Feature pipeline on the unfiltered achromatic channel, normalised to [0, 1].
  std::vector<float> y(n);
  for (std::size_t i = 0; i < n; ++i) y[i] = (opp[0][i] + 16.0f) / 116.0f;
  for (int point = 0; point < 2; ++point) {
    std::vector<float> along, across;
    feature_kernels(ppd, point == 1, along, across);
    const auto fx = filter_separable(y, w, h, along, across);
    const auto fy = filter_separable(y, w, h, across, along);
    auto& mag = point ? p.point : p.edge;
    mag.resize(n);
    for (std::size_t i = 0; i < n; ++i) mag[i] = std::hypot(fx[i], fy[i]);
  }
  return p;
}

}  // namespace

FlipMap ldr_flip(const DisplayImage& reference, const DisplayImage& test, double ppd) {
  if (reference.width != test.width || reference.height != test.height)
    throw std::invalid_argument("ldr_flip: images differ in size");
  if (!(ppd > 0.0)) throw std::invalid_argument("ldr_flip: pixels per degree must be positive");
  const ColorSpaces cs;
  const Prepared r = prepare(cs, reference, ppd), t = prepare(cs, test, ppd);
  const double cmax = std::pow(flip_detail::hunt_hyab_max(), kQc);
  const double pccmax = kPc * cmax;
  FlipMap m;
  m.width = reference.width;
  m.height = reference.height;
  const std::size_t n = static_cast<std::size_t>(m.width) * m.height;
  m.error.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double dl = std::abs(r.lab[0][i] - t.lab[0][i]);
    const double dab = std::hypot(r.lab[1][i] - t.lab[1][i], r.lab[2][i] - t.lab[2][i]);
    const double dc = std::pow(dl + dab, kQc);
    const double ec = dc < pccmax ? (kPt / pccmax) * dc : kPt + (dc - pccmax) / (cmax - pccmax) * (1.0 - kPt);
    const double df = std::max(std::abs(r.edge[i] - t.edge[i]), std::abs(r.point[i] - t.point[i]));
    const double ef = std::pow(df / std::numbers::sqrt2, kQf);
    m.error[i] = static_cast<float>(std::pow(ec, 1.0 - ef));
  }
  return m;
}

}  // namespace mpsfx::render
