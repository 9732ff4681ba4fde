// The exact (consistent) projection of the semi-implicit step: solver setting ppe_operator = "projection".
//
// Source: Cummins & Rudman (1999), "An SPH projection method", J. Comput. Phys. 152:584 (exact projection: the
// pressure equation is the composition of the discrete divergence and gradient actually used, not a separate
// Laplacian), with per-particle densities as in the multiphase projection of Hu & Adams (2007), J. Comput. Phys.
// 227:264. In MPS operators (Koshizuka & Oka 1996, radius re_gradient):
//   divergence   (D u)_k = (d/n0) sum_j (u_j - u_k) . e_kj,          e_kj = (x_j - x_k) w_kj / |x_j - x_k|^2
//   gradient     (G p)_i = (d/n0) sum_j (p_i + p_j) e_ij  =  -(D^T p)_i   (the momentum-conserving form)
//   PPE          D M^-1 D^T p = (s - D u*) / dt,     u = u* + dt M^-1 D^T p,     M = diag(rho_i)
// so D u = s holds to solver tolerance whatever the density jump. The correction is the M-orthogonal projection
// onto {D u = s}: for s = 0 it never adds kinetic energy, which bounds the velocity the pressure can give a gas
// particle 800x lighter than its water neighbours (the Laplacian form of the PPE, inconsistent with the gradient,
// does not have that bound: docs/bubble.md). s = beta (n* - n0) / (n0 dt) restores the number density
// (beta = mixed_gamma with the mixed source, relaxation with the standard one).
//
// Shape correction (projection_divergence "corrected", "corrected_liquid", "corrected_bulk"). On a lattice the MPS
// divergence of a linear field is exact, since (d/n0) sum_j w_kj r_kj r_kj^T / |r_kj|^2 = I there. Particles moved by a
// strain rate S lose that isotropy: the sum becomes tr(B)/d I + B', with B' growing like the strain, and D u = tr(B)
// div u + d B' : S for a linear field. D u = 0 then forbids the very strain that deformed the arrangement, a locking:
// the projection removes it every step (a Taylor-Green cell loses 79 % of its energy in 0.25 s with viscosity taking
// 2 %, and Hysing's bubble rises 2.6x too slowly, tests ProjectionDivergence.* and HysingRisingBubble.*). Each
// corrected row uses e_kj = (1/n0) w_kj C_k r_kj / |r_kj|^2 with C_k = tr(B_k) B_k^-1, B_k = (1/n0) sum_j w_kj r_kj
// r_kj^T / |r_kj|^2 (the corrective matrix of Randles & Libersky 1996, Khayyer & Gotoh 2011, J. Comput. Phys. 230:3093,
// here rescaled by tr B_k): D u = tr(B_k) div u for every linear u, and on a lattice C_k = d I, the MPS row itself. The
// rescaling keeps the MPS magnitude, which grows with the number density where particles crowd (the full inverse B^-1
// divides it out; measured: the same rise, not kept). Rows keep the MPS form where the neighbourhood is truncated (n_k
// below surface_threshold n0, or a free-surface particle within re: corrected, the water/air bubble's splash after the
// burst diverged at 0.254 s) or B_k is too one-sided to invert (smallest eigenvalue below a quarter of the mean). The
// gradient stays -D^T, so the correction is still an M-orthogonal projection: it never adds kinetic energy.
// Which rows: "corrected" all; "corrected_liquid" all but the gas particles' (corrected gas rows let water flood a
// bubble of air); "corrected_bulk" only those of non-gas particles with no gas particle within re_gradient, so both
// sides of a liquid-gas interface keep the MPS form. At water/air (l0 = 1 mm, eight runs with the inverse-mass
// density correction) that keeps the bubble in one body better than "corrected_liquid" (smallest largest cluster
// 41-55 of 60 against 44-45) while the bulk water flows round it unlocked (rise 0.115 m/s against Collins' 0.108;
// "mps" 0.088, and with "mps" the bubble without tension held together as well as with it). At 0.5 mm the bubble
// stalls or splits (docs/bubble.md).
// Unknowns: the usual PPE particles (fluid and walls near fluid, not Dirichlet); walls have no velocity (M^-1 = 0);
// dummy walls take no part in either operator, as in the MPS gradient.
#include <algorithm>

#include <Eigen/Sparse>
#include <fmt/format.h>

#include "sim/mps/solver.h"
#include "sim/util/error.h"
#include "sim/util/parallel.h"

namespace mpsfx::mps {

template <int D>
void MpsSolver<D>::assemble_projection(double dt) {
  const std::size_t n = p_.size();
  vel_index_.assign(n, -1);
  int nf = 0;
  for (std::size_t i = 0; i < n; ++i)
    if (is_fluid(i) && need_[i]) vel_index_[i] = nf++;
  const std::size_t m = row_particle_.size();
  const double re2 = cg_.re * cg_.re, c = double(D) / cg_.n0;

  std::vector<Eigen::Triplet<double>> t;
  t.reserve(m * 16 * D);
  ustar_.resize(Eigen::Index(nf) * D);
  minv_.resize(Eigen::Index(nf) * D);
  const bool smooth = multi_density_ && !rho_s_.empty() && s_.ppe_density == SolverSettings::PpeDensity::PairMean;
  for (std::size_t i = 0; i < n; ++i)
    if (vel_index_[i] >= 0)
      for (int a = 0; a < D; ++a) {
        ustar_[Eigen::Index(vel_index_[i]) * D + a] = p_.v[i][a];
        minv_[Eigen::Index(vel_index_[i]) * D + a] = 1.0 / (smooth ? rho_s_[i] : rho(i));
      }
  using Mat = Eigen::Matrix<double, D, D>;
  const auto mode = s_.projection_divergence;
  // f(j, x_j - x_k, |x_j - x_k|^2) for every pressure neighbour j of k within re_gradient (both passes of a row).
  auto for_pairs = [&](std::size_t k, auto&& f) {
    for (auto q = nl_.begin(k); q < nl_.end(k); ++q) {
      const auto j = nl_.index[q];
      if (!has_pressure(j)) continue;
      const Vec d = p_.x[j] - p_.x[k];
      const double r2 = d.squaredNorm();
      if (r2 >= re2 || r2 == 0.0) continue;
      f(j, d, r2);
    }
  };
  std::vector<Mat> Cs(m, Mat::Identity() * double(D));
  std::vector<char> shaped_row(m, 0), closable_row(m, 0);
  for (std::size_t r = 0; r < m; ++r) {
    const auto k = row_particle_[r];
    Mat& C = Cs[r];
    bool shaped = false;  // false: the MPS row, computed exactly as before the correction existed (bit for bit)
    using PD = SolverSettings::ProjectionDivergence;
    const bool gas_row = is_fluid(k) && mats_[p_.material[k]].gas;
    bool open = false;      // a free-surface (Dirichlet) particle within re_gradient
    bool gas_near = false;  // a gas particle within re_gradient (corrected_bulk leaves such rows MPS)
    for (auto q = nl_.begin(k); q < nl_.end(k); ++q) {
      const auto j = nl_.index[q];
      if (!is_fluid(j) || (p_.x[j] - p_.x[k]).squaredNorm() >= re2) continue;
      open = open || surface_[j];
      gas_near = gas_near || mats_[p_.material[j]].gas;
    }
    const bool full = !open && p_.n[k] >= s_.surface_threshold * cn_.n0;
    if (full && (mode == PD::Corrected || (mode == PD::CorrectedLiquid && !gas_row) ||
                 (mode == PD::CorrectedBulk && !gas_row && !gas_near))) {
      Mat B = Mat::Zero();
      for_pairs(k, [&](auto, const Vec& d, double r2) {
        B += (weight(std::sqrt(r2), cg_.re) / (r2 * cg_.n0)) * d * d.transpose();
      });
      if (moment_well_conditioned<D>(B, 0.25)) {
        C = B.trace() * B.inverse();
        shaped = true;
      }
    }
    shaped_row[r] = shaped;
    closable_row[r] = !open && is_fluid(k);
  }
  // Closed control volumes (projection_closure "zero_sum"). MPS pair vectors e_kj are antisymmetric, but their sum
  // s_k over a row vanishes only on a symmetric neighbourhood, so -D^T (the momentum-conserving gradient) pushes a
  // particle with s_k != 0 even where the pressure is uniform, by 2 p s_k: at water/air the gas, 800x lighter, is
  // kicked by the hydrostatic pressure it sits in as soon as it leaves the lattice, and the projection stops carrying
  // the water above it (docs/bubble.md). Each pair vector gets the antisymmetric correction -omega_kj (c_k - c_j),
  // omega_kj = (d/n0) w_kj / |r_kj|, with c the solution of the graph-Laplacian system sum_j omega_kj (c_k - c_j) =
  // s_k on the closed rows: the MPS (unshaped) rows of fluid particles with no free-surface particle within
  // re_gradient, c = 0 elsewhere (walls, the free surface's neighbours, whose truncated sums are the surface's
  // normal). Every closed row then sums to zero, so -D^T p vanishes for a uniform p wherever all the rows round a
  // particle are closed (test ProjectionClosure.*), and the sum of D over a closed region telescopes to its boundary
  // pairs (a discrete divergence theorem). D u of a uniform u stays 0 (D acts on differences). One sparse LDLT
  // factorisation a step (the graph Laplacian is symmetric positive definite where a closed row touches c = 0).
  // projection_closure_fraction f < 1 applies f times the correction on the pairs that touch an interface particle
  // (a fluid particle with a fluid particle of another material within re_gradient); the others are closed fully.
  // A uniform pressure then keeps up to (1 - f) of the MPS push 2 p s_k at the interface, a repulsion between
  // particles where p > 0 (a background pressure, in SPH terms) that holds the two phases apart: fully closed,
  // nothing did, a static water/air bubble's gas spread into the water and the rising one split. Applied
  // everywhere, the same remainder also kicked the bulk gas and let the water over it sag 4x as much. The bubble
  // scenes use 0.9 (docs/bubble.md).
  auto mps_pair = [c](double w, double r2, const Vec& d) { return Vec((c * w / r2) * d); };  // e_kj of an MPS row
  auto omega = [c](double w, double r2) { return c * w / std::sqrt(r2); };                   // the closure's weight
  std::vector<Vec> closure;
  std::vector<char> interface_particle;  // only where the fraction applies
  if (s_.projection_closure == SolverSettings::ProjectionClosure::ZeroSum && s_.projection_closure_fraction < 1.0) {
    interface_particle.assign(n, 0);
    parallel_over(n, [&](std::size_t k) {
      if (!is_fluid(k)) return;
      for (auto q = nl_.begin(k); q < nl_.end(k); ++q) {
        const auto j = nl_.index[q];
        if (is_fluid(j) && p_.material[j] != p_.material[k] && (p_.x[j] - p_.x[k]).squaredNorm() < re2) {
          interface_particle[k] = 1;
          return;
        }
      }
    });
  }
  auto closure_fraction = [&](std::size_t k, std::size_t j) {
    return interface_particle.empty() || !(interface_particle[k] || interface_particle[j])
               ? 1.0 : s_.projection_closure_fraction;
  };
  if (s_.projection_closure == SolverSettings::ProjectionClosure::ZeroSum) {
    std::vector<int> in(m, -1);
    std::vector<std::uint32_t> members;
    for (std::size_t r = 0; r < m; ++r)
      if (!shaped_row[r] && closable_row[r]) { in[r] = int(members.size()); members.push_back(std::uint32_t(r)); }
    if (!members.empty()) {
      std::vector<Eigen::Triplet<double>> lt;
      Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(Eigen::Index(members.size()), D);
      for (std::size_t q = 0; q < members.size(); ++q) {
        const auto k = row_particle_[members[q]];
        double diag = 0.0;
        for_pairs(k, [&](auto j, const Vec& d, double r2) {
          const double w = weight(std::sqrt(r2), cg_.re);
          const Vec e = mps_pair(w, r2, d);
          for (int a = 0; a < D; ++a) rhs(Eigen::Index(q), a) += e[a];
          const double om = omega(w, r2);
          diag += om;
          const int rj = unknown_[j];
          if (rj >= 0 && in[rj] >= 0) lt.emplace_back(int(q), in[rj], -om);
        });
        // A component of closed rows touching no c = 0 row (none seen in practice) would leave L singular with a
        // consistent right-hand side (its pair vectors cancel in the sum); the relative 1e-12 keeps it definite. A
        // row with no pair at all (a lone gas particle in a splash: gas is never Dirichlet) sums to zero already:
        // c = 0 there (its zero diagonal had made the factorisation fail, at l0 = 0.5 mm after the burst).
        lt.emplace_back(int(q), int(q), diag > 0.0 ? diag * (1.0 + 1e-12) : 1.0);
      }
      SparseMatrix L(Eigen::Index(members.size()), Eigen::Index(members.size()));
      L.setFromTriplets(lt.begin(), lt.end());
      Eigen::SimplicialLDLT<SparseMatrix> ldlt(L);
      const Eigen::MatrixXd cs = ldlt.solve(rhs);
      if (ldlt.info() != Eigen::Success || !cs.allFinite())
        throw DivergenceError(fmt::format("step {}, t = {:.6g} s: the projection's zero-sum closure could not be solved "
                                          "({} closed rows)", steps_ + 1, time_, members.size()));
      closure.assign(n, Vec::Zero());
      for (std::size_t q = 0; q < members.size(); ++q)
        for (int a = 0; a < D; ++a) closure[row_particle_[members[q]]][a] = cs(Eigen::Index(q), a);
    }
  }
  for (std::size_t r = 0; r < m; ++r) {
    const auto k = row_particle_[r];
    const Mat& C = Cs[r];
    const bool shaped = shaped_row[r];
    Vec sum = Vec::Zero();
    for_pairs(k, [&](auto j, const Vec& d, double r2) {
      const double w = weight(std::sqrt(r2), cg_.re);
      Vec e = shaped ? Vec((w / (r2 * cg_.n0)) * (C * d)) : mps_pair(w, r2, d);
      if (!shaped && !closure.empty()) e -= closure_fraction(k, j) * omega(w, r2) * (closure[k] - closure[j]);
      sum += e;
      if (vel_index_[j] >= 0)
        for (int a = 0; a < D; ++a) t.emplace_back(int(r), vel_index_[j] * D + a, e[a]);
    });
    if (vel_index_[k] >= 0)
      for (int a = 0; a < D; ++a) t.emplace_back(int(r), vel_index_[k] * D + a, -sum[a]);
  }
  div_.resize(Eigen::Index(m), Eigen::Index(nf) * D);
  div_.setFromTriplets(t.begin(), t.end());
  const Eigen::SparseMatrix<double, Eigen::RowMajor> dw = div_ * minv_.asDiagonal();
  A_ = SparseMatrix(dw * div_.transpose());
  const double alpha = s_.compressibility / (dt * dt);
  if (alpha > 0)
    for (Eigen::Index r = 0; r < A_.outerSize(); ++r) A_.coeffRef(r, r) += alpha;
  A_.makeCompressed();

  const Eigen::VectorXd du = div_ * ustar_;
  const double beta = s_.source == SolverSettings::Source::TanakaMasunaga2010 ? s_.mixed_gamma : s_.relaxation;
  b_.resize(Eigen::Index(m));
  x_.resize(Eigen::Index(m));
  const bool by_position = s_.projection_density != SolverSettings::ProjectionDensity::Velocity;
  if (by_position) density_rhs_.resize(Eigen::Index(m));
  for (std::size_t r = 0; r < m; ++r) {
    const auto k = row_particle_[r];
    // A wall particle with no fluid within re_gradient has an empty row: no velocity can change its divergence,
    // so it asks for none (its pressure, then 0, moves nothing either way).
    const bool empty = div_.outerIndexPtr()[r + 1] == div_.outerIndexPtr()[r];
    const double s = empty ? 0.0 : beta * (p_.n[k] - cn_.n0) / (cn_.n0 * dt);
    if (by_position) {
      density_rhs_[Eigen::Index(r)] = s * dt;  // the displacement's divergence
      b_[Eigen::Index(r)] = -du[Eigen::Index(r)] / dt;
    } else {
      b_[Eigen::Index(r)] = (s - du[Eigen::Index(r)]) / dt;
    }
    x_[Eigen::Index(r)] = empty ? 0.0 : p_.p[k];  // warm start
  }
}

// u = u* + dt M^-1 D^T p with the pressure the solver returned (solve_ppe stores it, clamped only if asked:
// clamping breaks D u = s, so the projection's default keeps negative pressures).
template <int D>
void MpsSolver<D>::correct_projection(double dt) {
  Eigen::VectorXd pr(Eigen::Index(row_particle_.size()));
  for (std::size_t r = 0; r < row_particle_.size(); ++r) pr[Eigen::Index(r)] = p_.p[row_particle_[r]];
  const Eigen::VectorXd du = dt * minv_.cwiseProduct(div_.transpose() * pr);
  for (std::size_t i = 0; i < p_.size(); ++i) {
    const int f = vel_index_[i];
    if (f < 0) continue;
    const Vec dv = du.segment<D>(Eigen::Index(f) * D);
    p_.v[i] += dv;
    p_.x[i] += dt * dv;
  }
  if (s_.projection_density == SolverSettings::ProjectionDensity::Velocity || row_particle_.empty()) return;
  // The density correction as a displacement only (no velocity): (A + eps diag A) q = s dt, dx = M^-1 D^T q
  // ("position"), or with D D^T in place of A = D M^-1 D^T and dx = D^T q ("position_uniform"). Weighted by the
  // inverse masses the displacement moves a gas particle ~800x as far as a water particle for the same q: at
  // water/air with mixed_gamma 0.1 that shreds the bubble (largest cluster 13-33 of 60 in single runs), while the
  // uniform one keeps it (the scenes: >= 43 at Courant 0.19-0.21) with the water's mean n/n0 <= 1.05 away from its
  // surface; at mixed_gamma 0.01 both leave the water compressed by 11-16 % (docs/bubble.md).
  const bool uniform = s_.projection_density == SolverSettings::ProjectionDensity::PositionUniform;
  SparseMatrix Ae;
  if (uniform) {
    // A's compressibility term too: alpha / dt^2 on every diagonal, times the heaviest fluid's density (for one
    // density this matrix is rho A, so the displacement is the inverse-mass one; test ProjectionDensity.*). It keeps
    // rows with few fluid neighbours (walls at the edge of the gradient's reach) as definite as A keeps them.
    double rho_max = 0.0;
    for (const auto& mat : mats_)
      if (!mat.is_wall) rho_max = std::max(rho_max, mat.density);
    Ae = SparseMatrix(div_ * div_.transpose());
    const double alpha = s_.compressibility * rho_max / (dt * dt);
    if (alpha > 0)
      for (Eigen::Index r = 0; r < Ae.outerSize(); ++r) Ae.coeffRef(r, r) += alpha;
  } else {
    Ae = A_;
  }
  Ae.makeCompressed();
  for (Eigen::Index r = 0; r < Ae.outerSize(); ++r) Ae.coeffRef(r, r) *= 1.0 + s_.density_regularisation;
  // A direct solver is shared with the pressure solve: Ae has A's pattern (D D^T too), so its analysis is reused.
  if (!density_solver_ && !solver_->direct())
    density_solver_ = make_linear_solver(s_.linear_solver, s_.tolerance, s_.max_iterations);
  LinearSolver& density_solver = density_solver_ ? *density_solver_ : *solver_;
  Eigen::VectorXd q = Eigen::VectorXd::Zero(density_rhs_.size());
  const SolveStats st = density_solver.solve(Ae, density_rhs_, q);
  if (!st.converged) throw DivergenceError("the projection's density correction did not converge");
  const Eigen::VectorXd dx = uniform ? Eigen::VectorXd(div_.transpose() * q)
                                     : Eigen::VectorXd(minv_.cwiseProduct(div_.transpose() * q));
  for (std::size_t i = 0; i < p_.size(); ++i)
    if (vel_index_[i] >= 0) p_.x[i] += dx.segment<D>(Eigen::Index(vel_index_[i]) * D);
}

template void MpsSolver<2>::assemble_projection(double);
template void MpsSolver<3>::assemble_projection(double);
template void MpsSolver<2>::correct_projection(double);
template void MpsSolver<3>::correct_projection(double);

}  // namespace mpsfx::mps
