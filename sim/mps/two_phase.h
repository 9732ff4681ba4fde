#pragma once
// Two fluids of very different density (water and air) in one semi-implicit MPS step.
//
// Source: Shakibaeinia & Jin (2012), "MPS mesh-free particle method for multiphase flows", Comput. Methods Appl.
// Mech. Engrg. 229-232:13-26: the pressure term of each phase is (1/rho) grad p, and both the
// PPE Laplacian  div((1/rho) grad p)_i = (2D / (lambda n0)) sum_j (p_j - p_i) w_ij / rho_ij  and the pressure
// gradient  ((1/rho) grad p)_i = (D / n0) sum_j (p_j - p_i) r_ij w_ij / (|r_ij|^2 rho_ij)  use the pair density
// rho_ij = (rho_i + rho_j) / 2. Using the same pair density in both operators keeps the projection consistent
// across the interface: a light particle next to water sees the water's pressure difference divided by ~rho_w/2,
// not by its own density (which would accelerate interface air particles ~1000 g in a hydrostatic column).
//
// Our addition: the MPS stabilising shift p_j - p_min (Koshizuka & Oka 1996) is split off as its own term,
//   sum_j (p_j - p_i) K_ij / rho_ij  +  (p_i - p_min) / rho_stab * sum_j K_ij,   K_ij = r_ij w_ij / |r_ij|^2,
// with rho_stab the largest pair density around i. For one fluid this is exactly the standard gradient. Across
// the interface the pressure differs by the Laplace jump and the hydrostatic head; weighting that repulsive
// shift by the air's 1/rho_ij = 1/1.2 would push every interface air particle with ~10^4 m/s^2, and dropping
// the shift (plain differences) or taking p_min per phase leaves the particles unstable (tested: a bubble at a
// density ratio 1.001 blows up within 0.04 s either way).
//
// Interface viscosity: the harmonic mean of the dynamic viscosities, mu_ij = 2 mu_i mu_j / (mu_i + mu_j), the
// flux-continuity average used for multiphase MPS by Shakibaeinia & Jin (2012) (a series resistance: the
// shear stress across the interface is continuous).
#include <vector>

#include "sim/mps/kernel.h"
#include "sim/mps/neighbor_grid.h"
#include "sim/mps/operators.h"
#include "sim/mps/particles.h"
#include "sim/mps/solver.h"

namespace mpsfx::mps {

// rho_i, rho_j: fluid densities, 0 for a wall; walls take the fluid's density (rho_ref between two walls).
inline double pair_density(double rho_i, double rho_j, double rho_ref) {
  if (rho_i > 0 && rho_j > 0) return 0.5 * (rho_i + rho_j);
  return rho_i > 0 ? rho_i : (rho_j > 0 ? rho_j : rho_ref);
}

inline double interface_viscosity(double mu_i, double mu_j) {
  return mu_i + mu_j > 0 ? 2.0 * mu_i * mu_j / (mu_i + mu_j) : 0.0;
}

// ((1/rho) grad p)_i of fluid particle i with the pair densities above; dummy walls carry no pressure.
// Density smoothed across the interface (Khayyer & Gotoh 2013, J. Comput. Phys. 242:211; also Duan et al. 2017,
// Comput. Methods Appl. Mech. Engrg. 318:636): rho~_i = (rho_i w0 + sum_j rho_j w_ij) / (w0 + sum_j w_ij) over
// fluid neighbours, w0 = self_weight x the weight of a neighbour at distance l0 (self_weight = 1: a particle's own
// density counts like one nearest neighbour). Interior particles keep their own density exactly; the jump of 1000 at a
// water-air interface is spread over about one influence radius, which bounds the acceleration of interface air.
template <int D>
void smoothed_density(const Particles<D>& p, const std::vector<MaterialProps>& mats, const std::vector<char>& need,
                      const NeighborList& nl, double re, std::vector<double>& out, double self_weight = 1.0) {
  const std::size_t n = p.size();
  out.assign(n, 0.0);
  const double w0 = self_weight * weight(re / 2.1, re);
  for (std::size_t i = 0; i < n; ++i) {
    const double rho_i = mats[p.material[i]].is_wall ? 0.0 : mats[p.material[i]].density;
    if (p.type[i] != ParticleType::Fluid || !need[i]) { out[i] = rho_i; continue; }
    double s = rho_i * w0, ws = w0;
    for (auto k = nl.begin(i); k < nl.end(i); ++k) {
      const auto j = nl.index[k];
      if (p.type[j] != ParticleType::Fluid) continue;
      const double w = weight((p.x[j] - p.x[i]).norm(), re);
      s += mats[p.material[j]].density * w;
      ws += w;
    }
    out[i] = s / ws;
  }
}

// ((1/rho) grad p)_i of fluid particle i with the pair densities above (rho: per particle, smoothed); dummy
// walls carry no pressure.
template <int D>
VecD<D> two_phase_gradient(std::size_t i, const Particles<D>& p, const std::vector<double>& rho,
                           const NeighborList& nl, double re, double n0) {
  const double rho_i = rho[i];
  const double re2 = re * re;
  double pmin = p.p[i], rho_stab = rho_i;
  VecD<D> g = VecD<D>::Zero(), k_sum = VecD<D>::Zero();
  for (auto k = nl.begin(i); k < nl.end(i); ++k) {
    const auto j = nl.index[k];
    if (p.type[j] == ParticleType::DummyWall) continue;
    const VecD<D> d = p.x[j] - p.x[i];
    const double r2 = d.squaredNorm();
    if (r2 >= re2 || r2 == 0.0) continue;
    const double w = weight(std::sqrt(r2), re);
    const double rho_ij = pair_density(rho_i, p.type[j] == ParticleType::Fluid ? rho[j] : 0.0, rho_i);
    pmin = std::min(pmin, p.p[j]);
    rho_stab = std::max(rho_stab, rho_ij);
    g += ((p.p[j] - p.p[i]) * w / (r2 * rho_ij)) * d;
    k_sum += (w / r2) * d;
  }
  return (double(D) / n0) * (g + ((p.p[i] - pmin) / rho_stab) * k_sum);
}

}  // namespace mpsfx::mps
