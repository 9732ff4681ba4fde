#include "sim/mps/surface_tension.h"

#include <cmath>
#include <numbers>
#include <utility>

#include <Eigen/Dense>

#include "sim/mps/two_phase.h"
#include "sim/util/parallel.h"

namespace mpsfx::mps {
namespace {

// The per-particle passes below, in blocks of 512.
template <class F>
void parallel_over(std::size_t n, F&& f) {
  mpsfx::parallel_over(n, std::forward<F>(f), 512);
}

// Lattice sums for a particle at the origin of the cell-centred lattice (unit spacing), self excluded.
// full: every site with r < re; flat: sites with y <= 0 (a particle in the top row of a half-space).
// g_flat: the MPS gradient (D/n0) sum w y / r^2 over the sites with y < 0, in units of 1/l0: the pressure gradient
// a particle feels from a step of 1 Pa between its row and the rows on one side of it.
struct CountSums { double full = 0, flat = 0, second = 0, g_flat = 0; };
CountSums count_sums(int dim, double re_st, double re_g) {
  CountSums c;
  const int k = static_cast<int>(std::ceil(std::max(re_st, re_g))) + 1;
  const int kz = dim == 3 ? k : 0;
  double n0g = 0, g = 0;
  for (int x = -k; x <= k; ++x)
    for (int y = -k; y <= k; ++y)
      for (int z = -kz; z <= kz; ++z) {
        if (x == 0 && y == 0 && z == 0) continue;
        const double r = std::sqrt(double(x * x + y * y + z * z));
        if (r < re_st) {
          c.full += 1;
          if (y <= 0) c.flat += 1;
          if (y <= 1) c.second += 1;
        }
        const double w = weight(r, re_g);
        n0g += w;
        if (y < 0) g += w * (-y) / (r * r);
      }
  c.g_flat = dim * g / n0g;
  return c;
}

// Densities of the liquid and of the lightest other fluid (0: none, the atmosphere only).
void phase_densities(const std::vector<MaterialProps>& mats, const std::vector<char>& liquid, double& rho_l,
                     double& rho_g) {
  rho_l = 0;
  rho_g = std::numeric_limits<double>::infinity();
  for (std::size_t m = 0; m < mats.size(); ++m) {
    if (mats[m].is_wall) continue;
    if (liquid[m]) rho_l = std::max(rho_l, mats[m].density);
    else rho_g = std::min(rho_g, mats[m].density);
  }
  if (!std::isfinite(rho_g)) rho_g = 0;
}

std::vector<char> liquid_mask(const SurfaceTensionSettings& s, const std::vector<MaterialProps>& mats) {
  std::vector<char> liq(mats.size(), 0);
  for (auto m : s.liquid)
    if (m < liq.size()) liq[m] = 1;
  return liq;
}

template <int D>
Eigen::Vector3d to3(const Eigen::Matrix<double, D, 1>& v) {
  Eigen::Vector3d o = Eigen::Vector3d::Zero();
  o.head<D>() = v;
  return o;
}

}  // namespace

std::string surface_tension_model_name(SurfaceTensionSettings::Model m) {
  switch (m) {
    case SurfaceTensionSettings::Model::Nomura2001: return "nomura2001";
    case SurfaceTensionSettings::Model::Brackbill1992: return "csf_brackbill1992";
    default: return "none";
  }
}

double lens_fraction(int dim, double re, double kappa) {
  const double a = re, k = std::abs(kappa);
  double f;
  if (dim == 3) {
    // Two spheres (radius a about P, radius R about O, |OP| = R): V = pi a^3 (8R - 3a) / (12 R), so the fraction
    // of the small ball inside is 1/2 - 3a/(16R); with the total curvature kappa = 2/R: 1/2 - 3 a kappa / 32.
    f = 0.5 - 3.0 * a * k / 32.0;
  } else {
    // Lens of circles of radii a (about P) and R = 1/k (about O) at distance R:
    //   area = a^2 acos(u) + R^2 acos(1 - 2u^2) - a R sqrt(1 - u^2),  u = a k / 2,
    // rewritten as a^2 acos(u) + (2/k^2) (asin(u) - u sqrt(1 - u^2)) to avoid cancellation at small k.
    const double u = std::min(1.0, 0.5 * a * k);
    const double tail = u < 1e-3 ? (2.0 / 3.0) * u * u * u + 0.2 * std::pow(u, 5)
                                 : std::asin(u) - u * std::sqrt(1.0 - u * u);
    const double area = k > 0 ? a * a * std::acos(u) + 2.0 * tail / (k * k) : 0.5 * std::numbers::pi * a * a;
    f = area / (std::numbers::pi * a * a);
  }
  return kappa >= 0 ? f : 1.0 - f;
}

double curvature_from_fraction(int dim, double re, double fraction) {
  const double kmax = (dim == 3 ? 4.0 : 2.0) / re * 0.999;  // R > re/2
  double lo = -kmax, hi = kmax;                              // lens_fraction decreases with kappa
  if (fraction >= lens_fraction(dim, re, lo)) return lo;
  if (fraction <= lens_fraction(dim, re, hi)) return hi;
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (lens_fraction(dim, re, mid) > fraction ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// ---------------------------------------------------------------------------------------------------------------
// Nomura et al. (2001): n_st counts every particle (weight 1) within r_st. On an interface the count is the
// fraction of the r_st-disk on the fluid side, which the lens geometry ties to the curvature; the count is taken
// relative to the flat-surface count so that a flat surface has exactly zero curvature. The normal is the MPS
// gradient of n_st (towards more particles, into the fluid). The force sigma kappa delta n acts on interface
// particles of the liquid; delta = c / l0. At a free surface c = g_flat, which makes the tension on one particle
// layer balance the MPS pressure gradient of a jump of sigma kappa across it (the particle is Dirichlet p = 0 and
// sees its neighbours from one side only). At a liquid-gas interface (interface_layers):
//  - "both" (the default since 2026-12-24): the first layers of the liquid and of the other fluid move with one
//    acceleration (as CSF's density scaling gives both phases one), one layer's force g_flat shared in proportion to
//    their densities: c = g_flat rho_i / (rho_i + rho_other) on the liquid particle, and each gas particle takes the
//    mean acceleration of the liquid interface particles with a normal within 1.5 l0 (the split is exact only where
//    both layers hold as many particles). The jump's pressure gradient pushes both layers apart; with the force on
//    the liquid alone nothing held the gas layer, and a static water/air bubble's gas spread through the water (rms
//    radius 1.8-3.6 R/sqrt 2 by 1 s in the closed tank) with no settled jump. The factor was chosen by measurement,
//    not derived: with the pair-density gradient each layer feels the jump's full gradient, which would ask for
//    twice this force, and that variant read the settled jump +66 to +131 % (docs/bubble.md, session 23). Shared,
//    the gas stays compact (1.0-1.3) and the settled jump is about -17 % of sigma/R at r_st = 3.1 l0 (-7 to -24 %
//    over four runs a radius, R = 3.5-6 l0, falling with R; StaticBubbleLong); at a density ratio 1 -12 / -3 / +11 %
//    for R/l0 = 6 / 8 / 10 (TwoFluidStaticDropProjection). The solver's ppe_density does not enter this factor;
//  - "liquid": the liquid's layer alone, c = g_flat rho_i / rho_ij with the PPE's pair density (two_phase.h),
//    balancing the jump's pressure gradient on that layer.
// Which particles count:
//  - atmosphere interface (free-surface liquid, few particles of any kind around): n_st counts liquid, gas and walls, so over a water
//    screen the air below counts as fluid and the force on the screen faces into it;
//  - liquid-gas interface (liquid with a gas particle within 1.5 l0: the first liquid layer): n_st counts liquid
//    and walls only. Not the count threshold of the atmosphere interface: around a bubble the liquid wraps the
//    interface particle (concave side), its count is above the flat-surface threshold for R below ~3 r_st, and
//    selecting by the count left a 4.4 l0 bubble with no tension at all (measured: Laplace jump 0 +- 3 Pa
//    instead of sigma/R = 16.5 Pa).
// Walls count as fluid (a wetting wall: no tension pulls the liquid off it).
template <int D>
SurfaceTension_Nomura2001<D>::SurfaceTension_Nomura2001(SurfaceTensionSettings s,
                                                        const std::vector<MaterialProps>& mats, double l0)
    : s_(std::move(s)), l0_(l0) {
  is_liquid_ = liquid_mask(s_, mats);
  for (const auto& m : mats) density_.push_back(m.is_wall ? 0.0 : m.density);
  double rho_l;
  phase_densities(mats, is_liquid_, rho_l, rho_gas_);
  rho_avg_ = 0.5 * (rho_l + rho_gas_);
  const CountSums c = count_sums(D, s_.radius, s_.re_gradient);
  n_full_ = c.full;
  n_flat_ = c.flat;
  // Interface particles: a count below the midpoint of the top row's and the second row's counts under a flat
  // surface. Counting (not the PPE's number-density flag) keeps a surface particle pushed slightly inwards on the
  // interface, so the force does not switch off and on as the layer breathes.
  n_edge_ = 0.5 * (c.flat + c.second);
  g_flat_ = c.g_flat;
}

template <int D>
double SurfaceTension_Nomura2001<D>::max_dt(const Particles<D>&, double l0) const {
  return s_.dt_factor * std::sqrt(rho_avg_ * l0 * l0 * l0 / (2.0 * std::numbers::pi * s_.sigma));
}

template <int D>
void SurfaceTension_Nomura2001<D>::accelerate(const ForceContext<D>& ctx, std::vector<Vec>& acc) {
  const auto& p = ctx.particles;
  const auto& nl = ctx.neighbors;
  const std::size_t n = p.size();
  const double rst = s_.radius * l0_, rst2 = rst * rst, ren = ctx.lattice_n.re, ren2 = ren * ren;
  const double layer2 = 2.25 * l0_ * l0_;  // a gas particle within 1.5 l0: the liquid's first layer at the gas
  auto fluid = [&](std::size_t j) { return p.type[j] == ParticleType::Fluid; };
  auto liquid_or_wall = [&](std::size_t j) { return !fluid(j) || is_liquid_[p.material[j]]; };
  auto listed = [&](std::size_t i) { return i + 1 < nl.offset.size(); };

  std::vector<double> c_all(n, 0.0), c_liq(n, 0.0), rho_other(n, 0.0);
  state_.kappa.assign(n, 0.0);
  state_.kind.assign(n, 0);
  state_.force.assign(n, Eigen::Vector3d::Zero());
  parallel_over(n, [&](std::size_t i) {
    if (!fluid(i) || !listed(i)) return;
    double ca = 0, cl = 0, rho_sum = 0, rho_cnt = 0;
    bool gas_layer = false;
    for (auto k = nl.begin(i); k < nl.end(i); ++k) {
      const auto j = nl.index[k];
      const double r2 = (p.x[j] - p.x[i]).squaredNorm();
      const bool lw = liquid_or_wall(j);
      if (r2 < rst2) { ca += 1; cl += lw; }
      if (r2 < ren2 && !lw) { rho_sum += density_[p.material[j]]; rho_cnt += 1; }
      gas_layer = gas_layer || (!lw && r2 < layer2);
    }
    c_all[i] = ca;
    c_liq[i] = cl;
    rho_other[i] = rho_cnt > 0 ? rho_sum / rho_cnt : 0.0;
    if (!is_liquid_[p.material[i]]) return;
    if (ca < n_edge_) state_.kind[i] = 1;
    else if (gas_layer) state_.kind[i] = 2;
  });

  std::vector<Vec> normal(n, Vec::Zero());
  parallel_over(n, [&](std::size_t i) {
    if (!state_.kind[i]) return;
    const std::vector<double>& c = state_.kind[i] == 1 ? c_all : c_liq;
    Vec g = Vec::Zero();
    for (auto k = nl.begin(i); k < nl.end(i); ++k) {
      const auto j = nl.index[k];
      if (!fluid(j)) continue;  // walls have no count of their own
      const Vec d = p.x[j] - p.x[i];
      const double r2 = d.squaredNorm();
      if (r2 >= rst2 || r2 == 0.0) continue;
      g += ((c[j] - c[i]) * weight(std::sqrt(r2), rst) / r2) * d;
    }
    const double gn = g.norm();
    if (gn > 0) normal[i] = g / gn;
    const double frac = 0.5 + (c[i] - n_flat_) / n_full_;
    state_.kappa[i] = curvature_from_fraction(D, rst, frac);
  });

  std::vector<double> kappa = state_.kappa;
  if (s_.smooth_curvature)
    parallel_over(n, [&](std::size_t i) {
      if (!state_.kind[i]) return;
      double s = state_.kappa[i], cnt = 1;
      for (auto k = nl.begin(i); k < nl.end(i); ++k) {
        const auto j = nl.index[k];
        if (state_.kind[j] != state_.kind[i] || (p.x[j] - p.x[i]).squaredNorm() >= rst2) continue;
        s += state_.kappa[j];
        cnt += 1;
      }
      kappa[i] = s / cnt;
    });

  const bool both = s_.interface_layers == SurfaceTensionSettings::InterfaceLayers::Both;
  parallel_over(n, [&](std::size_t i) {
    if (!state_.kind[i] || normal[i].squaredNorm() == 0.0) return;
    const double rho_i = density_[p.material[i]];
    double c = g_flat_;
    if (state_.kind[i] == 2 && both) c *= rho_i / (rho_i + rho_other[i]);
    else if (state_.kind[i] == 2 && s_.pair_mean_density) c *= rho_i / pair_density(rho_i, rho_other[i], rho_i);
    const Vec a = (s_.sigma * kappa[i] * c / (rho_i * l0_)) * normal[i];
    acc[i] += a;
    state_.kappa[i] = kappa[i];
    state_.force[i] = to3<D>(a);
  });
  if (!both) return;
  // The other fluid's first layer moves with the liquid's: the mean acceleration of the liquid-gas interface
  // particles that carry a force (those with a normal) within 1.5 l0. Two passes, so that the result does not
  // depend on the order of the particles.
  std::vector<Vec> other(n, Vec::Zero());
  std::vector<char> layer(n, 0);
  parallel_over(n, [&](std::size_t i) {
    if (!fluid(i) || !listed(i) || is_liquid_[p.material[i]]) return;
    Vec s = Vec::Zero();
    int cnt = 0;
    for (auto k = nl.begin(i); k < nl.end(i); ++k) {
      const auto j = nl.index[k];
      if (state_.kind[j] != 2 || normal[j].squaredNorm() == 0.0 || (p.x[j] - p.x[i]).squaredNorm() >= layer2)
        continue;
      s += state_.force[j].template head<D>();
      cnt += 1;
    }
    if (cnt > 0) { other[i] = s / cnt; layer[i] = 1; }
  });
  for (std::size_t i = 0; i < n; ++i) {
    if (!layer[i]) continue;
    acc[i] += other[i];
    state_.kind[i] = 3;
    state_.force[i] = to3<D>(other[i]);
  }
}

// ---------------------------------------------------------------------------------------------------------------
// Brackbill, Kothe & Zemach (1992): colour c = 1 in the liquid (and walls), 0 in the gas; the atmosphere has no
// particles and so counts as c = 0. Smoothed colour c~_i = sum_j c_j w(r_ij, r_st) / n0_st. Normal m = grad c~
// and curvature kappa = -div(m/|m|) use the MPS gradient and divergence with the matrix correction that makes them
// exact for linear fields on any neighbourhood (needed where the atmosphere side is empty). Force per volume
// sigma kappa m, density-scaled (Brackbill's eq. for rho-weighted CSF): acceleration sigma kappa m / rho_avg,
// rho_avg = (rho_liquid + rho_gas)/2, on every fluid particle with |m| l0 > 0.02 (both phases).
template <int D>
SurfaceTension_Brackbill1992<D>::SurfaceTension_Brackbill1992(SurfaceTensionSettings s,
                                                              const std::vector<MaterialProps>& mats, double l0)
    : s_(std::move(s)), l0_(l0) {
  is_liquid_ = liquid_mask(s_, mats);
  double rho_l, rho_g;
  phase_densities(mats, is_liquid_, rho_l, rho_g);
  rho_avg_ = 0.5 * (rho_l + rho_g);
  n0_st_ = lattice_constants(D, l0, s_.radius).n0;
}

template <int D>
double SurfaceTension_Brackbill1992<D>::max_dt(const Particles<D>&, double l0) const {
  return s_.dt_factor * std::sqrt(rho_avg_ * l0 * l0 * l0 / (2.0 * std::numbers::pi * s_.sigma));
}

// The corrected operators invert sum w r r^T / r^2 over a particle's neighbours. With a few nearly collinear
// neighbours (a lone drop in a splash) that matrix is near singular and the "exact" gradient and curvature blow up:
// at l0 = 0.5 mm a free-surface water particle with three neighbours went from 1.2 to 33 m/s in one step after the
// bubble's burst. Such a neighbourhood carries no interface to speak of: no normal, no curvature, no force there.
// Accepted: smallest eigenvalue at least a tenth of the mean (moment_well_conditioned, sim/mps/operators.h).
constexpr double kMomentFraction = 0.1;

template <int D>
void SurfaceTension_Brackbill1992<D>::accelerate(const ForceContext<D>& ctx, std::vector<Vec>& acc) {
  using Mat = Eigen::Matrix<double, D, D>;
  const auto& p = ctx.particles;
  const auto& nl = ctx.neighbors;
  const std::size_t n = p.size();
  const double rst = s_.radius * l0_, rst2 = rst * rst;
  auto fluid = [&](std::size_t j) { return p.type[j] == ParticleType::Fluid; };
  auto listed = [&](std::size_t i) { return i + 1 < nl.offset.size(); };
  auto colour = [&](std::size_t j) { return !fluid(j) || is_liquid_[p.material[j]] ? 1.0 : 0.0; };
  const double eps = 0.02 / l0_;

  state_.kappa.assign(n, 0.0);
  state_.kind.assign(n, 0);
  state_.force.assign(n, Eigen::Vector3d::Zero());
  std::vector<double> cs(n, 0.0);
  parallel_over(n, [&](std::size_t i) {
    if (!fluid(i) || !listed(i)) return;
    double s = 0;
    for (auto k = nl.begin(i); k < nl.end(i); ++k) {
      const auto j = nl.index[k];
      const double r2 = (p.x[j] - p.x[i]).squaredNorm();
      if (r2 < rst2) s += colour(j) * weight(std::sqrt(r2), rst);
    }
    cs[i] = s / n0_st_;
  });

  // Corrected MPS gradient: (sum w r r^T / r^2)^-1 sum w (f_j - f_i) r / r^2 over the chosen neighbours.
  std::vector<Vec> m(n, Vec::Zero());
  parallel_over(n, [&](std::size_t i) {
    if (!fluid(i) || !listed(i)) return;
    Mat M = Mat::Zero();
    Vec b = Vec::Zero();
    for (auto k = nl.begin(i); k < nl.end(i); ++k) {
      const auto j = nl.index[k];
      if (!fluid(j)) continue;
      const Vec d = p.x[j] - p.x[i];
      const double r2 = d.squaredNorm();
      if (r2 >= rst2 || r2 == 0.0) continue;
      const double w = weight(std::sqrt(r2), rst) / r2;
      M += w * d * d.transpose();
      b += w * (cs[j] - cs[i]) * d;
    }
    if (moment_well_conditioned<D>(M, kMomentFraction)) m[i] = M.ldlt().solve(b);
  });

  std::vector<char> on(n, 0);
  for (std::size_t i = 0; i < n; ++i) on[i] = m[i].norm() > eps;
  parallel_over(n, [&](std::size_t i) {
    if (!on[i]) return;
    const Vec ni = m[i].normalized();
    Mat M = Mat::Zero(), B = Mat::Zero();
    int cnt = 0;
    for (auto k = nl.begin(i); k < nl.end(i); ++k) {
      const auto j = nl.index[k];
      if (!fluid(j) || !on[j]) continue;
      const Vec d = p.x[j] - p.x[i];
      const double r2 = d.squaredNorm();
      if (r2 >= rst2 || r2 == 0.0) continue;
      const double w = weight(std::sqrt(r2), rst) / r2;
      M += w * d * d.transpose();
      B += w * (m[j].normalized() - ni) * d.transpose();  // B M^-1 = grad(n), so div n = tr(B M^-1)
      ++cnt;
    }
    if (cnt < D + 1 || !moment_well_conditioned<D>(M, kMomentFraction)) return;
    state_.kappa[i] = -(B * M.inverse()).trace();
    state_.kind[i] = colour(i) > 0 ? (p.n[i] < s_.surface_threshold * ctx.lattice_n.n0 ? 1 : 2) : 2;
  });

  // On the free surface the colour's divergence answers to the surface layer's number density as much as to its
  // shape; "fit" fits the curvature to the outermost particles' positions there (fit_free_surface_curvature).
  std::vector<char> geometric;
  if (s_.free_surface_curvature == SurfaceTensionSettings::FreeSurfaceCurvature::Fit)
    geometric = fit_free_surface_curvature(ctx, m, on);
  std::vector<double> kappa = state_.kappa;
  if (s_.smooth_curvature)
    parallel_over(n, [&](std::size_t i) {
      if (!state_.kind[i] || (!geometric.empty() && geometric[i])) return;
      double s = state_.kappa[i] * m[i].norm(), wsum = m[i].norm();
      for (auto k = nl.begin(i); k < nl.end(i); ++k) {
        const auto j = nl.index[k];
        if (!state_.kind[j] || (p.x[j] - p.x[i]).squaredNorm() >= rst2) continue;
        s += state_.kappa[j] * m[j].norm();
        wsum += m[j].norm();
      }
      kappa[i] = s / wsum;
    });

  parallel_over(n, [&](std::size_t i) {
    if (!state_.kind[i]) return;
    const Vec a = (s_.sigma * kappa[i] / rho_avg_) * m[i];
    acc[i] += a;
    state_.kappa[i] = kappa[i];
    state_.force[i] = to3<D>(a);
  });
}

// The free surface's curvature from the outermost particles' positions (free_surface_curvature "fit").
//
// Why: with no particles on the atmosphere's side, the smoothed colour of a free-surface particle is its share of
// a full neighbourhood, so it falls where the surface layer thins as it falls where the surface bends. Lifting the
// top row of a flat surface alone by a cos kx (the rows below left where they are) reads as a trough at each crest:
// kappa = -1.1 to -1.6 k^2 a for wavelengths of 12-48 l0 at r_st = 2.1 l0, and the crests are pushed further up; the
// same crests carried by an incompressible wave read +1.0 to +1.2 k^2 a (test
// SurfaceTension.CsfBendsACapillaryWaveBackToTheFlatSurface). On top of that the curvature's smoothing averages over
// +-2 l0, whose transfer is negative at wavelengths of 3-4 l0, so a grid-scale ripple is pushed up at its crests.
// Both grow as sigma / (rho l0^3): at l0 = 0.5 mm the surface over the rising bubble roughened to 0.6 l0 rms in
// 0.04 s (0.1 l0 without tension) and at 0.25 mm water particles left the surface by 0.01 s, 62 of them 2 l0 above
// it by 0.03 s (docs/bubble.md, session 24).
//
// What: a weighted least-squares quadric h(t) = a + b.t + t^T C t of the outermost particles' heights h along the
// outward normal over their tangent coordinates t, within r_st, kappa = -2 tr C / (1 + |b|^2)^(3/2) (> 0 on a crest, as
// for a drop; weight (1 - r^2/r_st^2)^2). The outermost particles are the free-surface ones (n < beta n0) with no
// particle more than l0/2 above them along the normal and less than 3 l0/4 aside (the top of a water screen too): a
// second-row particle that the number-density test flags would bend the fit by a spacing. A fit needs U + 1 points
// around the particle (their weighted mean tangent offset below half their rms spread: a row ending at a wall or a gap
// is not extrapolated). An outermost particle without a fit of its own (a row's end, a particle standing out of the
// surface, a loose one) gets no curvature. The other liquid particles that carry the force, with no gas within r_st,
// take the mean of the fits within r_st (the next rows) where an outermost particle is within r_st, or none; where
// none is, they carry no force. These curvatures are not smoothed further. The liquid-gas interface keeps the colour's
// divergence; the force's magnitude and direction (sigma kappa grad c / rho_avg) are the colour's everywhere. The top
// row of a capillary wave reads +0.51 / +0.68 / +0.84 / +0.96 / +0.99 k^2 a at 3 / 4 / 6 / 12 / 32 l0, whether the rows
// below move with it or not.
//
// What it does (docs/bubble.md, sessions 24-25): still tanks at l0 = 0.25 mm keep their surfaces (no particle 2 l0
// above it in a 6 x 3 mm tank by 0.2 s or a 24 x 3 mm one by 0.06 s; "colour" throws 44 off the 6 mm tank by 0.05 s:
// SurfaceTension.FittedCurvatureKeepsAFineFreeSurfaceInPlace). Session 24's form, which kept the colour's divergence
// where no outermost particle is within r_st and gave an outermost particle without a fit the mean of the fits beside
// it, kept the 6 mm tank only to 0.05 s (57 particles up by 0.16 s, from kappa l0 up to 0.6 in the walls' interior
// rows) and threw 62 off the 24 mm tank by 0.06 s. bubble_fine.json (0.25 mm) uses it: no loose water before 0.2 s
// against a spray from the walls from 0.01 s with "colour", the gas as much in one body. At the paper's 1 mm the bubble
// keeps less of its gas together between the surface and the burst (30.0 against 37.2 of 60 over nine Courant
// numbers; BubbleRise's three: 36 / 41 / 27 against 41 / 42 / 44) and at every spacing bursts later: bubble.json keeps
// "colour".

template <int D>
std::vector<char> SurfaceTension_Brackbill1992<D>::fit_free_surface_curvature(const ForceContext<D>& ctx,
                                                                 const std::vector<Vec>& m,
                                                                 const std::vector<char>& on) {
  constexpr int T = D - 1;                        // tangent dimensions
  constexpr int U = 1 + T + T * (T + 1) / 2;      // unknowns: a, b, C (upper triangle)
  using VecU = Eigen::Matrix<double, U, 1>;
  using MatU = Eigen::Matrix<double, U, U>;
  const auto& p = ctx.particles;
  const auto& nl = ctx.neighbors;
  const std::size_t n = p.size();
  const double rst = s_.radius * l0_, rst2 = rst * rst;
  auto fluid = [&](std::size_t j) { return p.type[j] == ParticleType::Fluid; };
  auto liquid = [&](std::size_t j) { return fluid(j) && is_liquid_[p.material[j]]; };
  std::vector<char> near_gas(n, 0);
  parallel_over(n, [&](std::size_t i) {
    if (!on[i] || !liquid(i)) return;
    for (auto k = nl.begin(i); k < nl.end(i); ++k) {
      const auto j = nl.index[k];
      if (fluid(j) && !liquid(j) && (p.x[j] - p.x[i]).squaredNorm() < rst2) { near_gas[i] = 1; return; }
    }
  });
  // The outermost layer: no particle (fluid or wall) above it along the outward normal, more than l0/2 up and less
  // than 3 l0/4 aside (a second-row particle that the number-density test flags has the top row there).
  std::vector<char> outer(n, 0);
  parallel_over(n, [&](std::size_t i) {
    if (state_.kind[i] != 1) return;  // liquid on the free surface (kind 1 is set only there)
    const Vec u = -m[i].normalized();
    for (auto k = nl.begin(i); k < nl.end(i); ++k) {
      const Vec d = p.x[nl.index[k]] - p.x[i];
      const double up = d.dot(u);
      if (up > 0.5 * l0_ && (d - up * u).squaredNorm() < 0.5625 * l0_ * l0_) return;
    }
    outer[i] = 1;
  });
  std::vector<char> fitted(n, 0);
  std::vector<double> kfit(n, 0.0);
  parallel_over(n, [&](std::size_t i) {
    if (!outer[i]) return;
    const Vec u = -m[i].normalized();  // outward
    Eigen::Matrix<double, D, T> tb;
    if constexpr (D == 2) {
      tb.col(0) = Vec(-u[1], u[0]);
    } else {
      Vec a0 = std::abs(u[0]) < 0.9 ? Vec::UnitX() : Vec::UnitY();
      Vec t1 = (a0 - a0.dot(u) * u).normalized();
      tb.col(0) = t1;
      tb.col(1) = u.cross(t1);
    }
    MatU A = MatU::Zero();
    VecU rhs = VecU::Zero();
    int count = 0;
    Eigen::Matrix<double, T, 1> tsum = Eigen::Matrix<double, T, 1>::Zero();
    double t2sum = 0, wsum = 0;
    auto add = [&](const Vec& d) {
      const double r2 = d.squaredNorm();
      const double w = (1.0 - r2 / rst2) * (1.0 - r2 / rst2);
      const Eigen::Matrix<double, T, 1> t = tb.transpose() * d / l0_;  // scaled for conditioning
      tsum += w * t;
      t2sum += w * t.squaredNorm();
      wsum += w;
      VecU row;
      row[0] = 1.0;
      for (int q = 0; q < T; ++q) row[1 + q] = t[q];
      int c = 1 + T;
      for (int q = 0; q < T; ++q)
        for (int r = q; r < T; ++r) row[c++] = (q == r ? 1.0 : 2.0) * t[q] * t[r];
      A += w * row * row.transpose();
      rhs += w * row * (u.dot(d) / l0_);
      ++count;
    };
    add(Vec::Zero());
    for (auto k = nl.begin(i); k < nl.end(i); ++k) {
      const auto j = nl.index[k];
      if (!outer[j]) continue;
      const Vec d = p.x[j] - p.x[i];
      if (d.squaredNorm() >= rst2) continue;
      add(d);
    }
    if (count < U + 1) return;
    // Neighbours on every side: a one-sided set (the row ending at a wall or a gap) extrapolates its quadric.
    if (tsum.squaredNorm() > 0.25 * t2sum * wsum) return;
    Eigen::SelfAdjointEigenSolver<MatU> es(A);
    if (es.eigenvalues()[0] < 1e-3 * es.eigenvalues()[U - 1]) return;
    // h / l0 in t / l0: C scales as 1 / l0.
    const VecU c = es.eigenvectors() *
                   (es.eigenvalues().cwiseInverse().asDiagonal() * (es.eigenvectors().transpose() * rhs));
    double tr = 0, b2 = 0;
    for (int q = 0; q < T; ++q) b2 += c[1 + q] * c[1 + q];
    {
      int idx = 1 + T;
      for (int q = 0; q < T; ++q)
        for (int r = q; r < T; ++r) { if (q == r) tr += c[idx]; ++idx; }
    }
    kfit[i] = -2.0 * tr / std::pow(1.0 + b2, 1.5) / l0_;
    fitted[i] = 1;
  });
  std::vector<char> geometric(n, 0);
  parallel_over(n, [&](std::size_t i) {
    if (fitted[i]) { state_.kappa[i] = kfit[i]; geometric[i] = 1; return; }
    if (!state_.kind[i] || !liquid(i) || near_gas[i]) return;
    // An outermost particle without a fit of its own (a row's end, a particle standing out of the surface or
    // loose): no curvature. The fits beside a particle that stands out bend the other way.
    if (outer[i]) { state_.kappa[i] = 0.0; geometric[i] = 1; return; }
    double s = 0;
    int c = 0, outer_near = 0;
    for (auto k = nl.begin(i); k < nl.end(i); ++k) {
      const auto j = nl.index[k];
      if ((p.x[j] - p.x[i]).squaredNorm() >= rst2) continue;
      outer_near += outer[j];
      if (!fitted[j]) continue;
      s += kfit[j];
      ++c;
    }
    // No free surface and no gas within r_st: the colour's gradient there comes from the walls or the particles'
    // disorder, not from an interface, and its divergence is noise (kappa l0 up to 0.6 at the walls of a still tank).
    if (!outer_near) { state_.kind[i] = 0; return; }
    state_.kappa[i] = c ? s / c : 0.0;
    geometric[i] = 1;
  });
  return geometric;
}

template <int D>
std::unique_ptr<ForceModel<D>> make_surface_tension(const SurfaceTensionSettings& s,
                                                    const std::vector<MaterialProps>& mats, double l0) {
  switch (s.model) {
    case SurfaceTensionSettings::Model::Nomura2001:
      return std::make_unique<SurfaceTension_Nomura2001<D>>(s, mats, l0);
    case SurfaceTensionSettings::Model::Brackbill1992:
      return std::make_unique<SurfaceTension_Brackbill1992<D>>(s, mats, l0);
    default: return nullptr;
  }
}

template class SurfaceTension_Nomura2001<2>;
template class SurfaceTension_Nomura2001<3>;
template class SurfaceTension_Brackbill1992<2>;
template class SurfaceTension_Brackbill1992<3>;
template std::unique_ptr<ForceModel<2>> make_surface_tension<2>(const SurfaceTensionSettings&,
                                                                const std::vector<MaterialProps>&, double);
template std::unique_ptr<ForceModel<3>> make_surface_tension<3>(const SurfaceTensionSettings&,
                                                                const std::vector<MaterialProps>&, double);

}  // namespace mpsfx::mps
