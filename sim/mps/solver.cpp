#include "sim/mps/solver.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>

#include <fmt/format.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include "sim/mps/pair_weights.h"
#include "sim/mps/two_phase.h"
#include "sim/util/error.h"
#include "sim/util/parallel.h"

namespace mpsfx::mps {
namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// join(acc, f(i)) over i < n, in fixed blocks joined in a fixed tree: the same result for any thread count (also
// for sums of doubles). For the per-step scans over every particle, which a big tank's walls make long.
template <class T, class F, class Join>
T reduce_over(std::size_t n, T init, F&& f, Join&& join) {
  return tbb::parallel_deterministic_reduce(
      tbb::blocked_range<std::size_t>(0, n, 8192), init,
      [&](const tbb::blocked_range<std::size_t>& r, T acc) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) acc = join(acc, f(i));
        return acc;
      },
      join);
}
}  // namespace

template <int D>
MpsSolver<D>::MpsSolver(Particles<D> particles, std::vector<MaterialProps> materials, SolverSettings settings,
                        Vec gravity, Vec domain_min, Vec domain_max, double l0)
    : p_(std::move(particles)), mats_(std::move(materials)), s_(settings), g_(gravity), dmin_(domain_min),
      dmax_(domain_max), l0_(l0) {
  cn_ = lattice_constants(D, l0, s_.re_number_density);
  cg_ = lattice_constants(D, l0, s_.re_gradient);
  cl_ = lattice_constants(D, l0, s_.re_laplacian);
  lap_visc_ = LaplacianCoeff::standard(D, cl_);
  lap_ppe_ = s_.laplacian == SolverSettings::Laplacian::KhayyerGotoh2010 ? LaplacianCoeff::higher_order(D, cl_)
                                                                         : LaplacianCoeff::standard(D, cl_);
  solver_ = make_linear_solver(s_.linear_solver, s_.tolerance, s_.max_iterations);
  for (const auto& a : mats_)
    for (const auto& b : mats_)
      multi_density_ |= !a.is_wall && !b.is_wall && a.density != b.density;
  build_neighbors();
  compute_number_density();
}

template <int D>
std::size_t MpsSolver<D>::scratch_bytes() const {
  return grid_.bytes() + nl_.bytes() + need_.capacity() + surface_.capacity() + unknown_.capacity() * sizeof(int) +
         row_particle_.capacity() * 4 + A_.nonZeros() * (sizeof(double) + sizeof(int)) +
         (b_.size() + x_.size()) * sizeof(double) + dv_.capacity() * sizeof(Vec);
}

template <int D>
typename MpsSolver<D>::StepLimits MpsSolver<D>::scan(std::vector<Vec>* acc, bool limits) const {
  // Spray (a fluid particle whose list is empty: nothing within the lists' radius h when they were built, so only
  // gravity moves it) may take the larger step spray_courant * l0 / |v|: it cannot come closer to another
  // particle than h - (spray_courant + courant) l0 within the step, nor to another spray particle than
  // h - 2 spray_courant l0; with h = 2.1 l0, 0.4 and 0.8 that leaves 0.9 l0 and 0.5 l0 (the collision distance).
  // The bulk's step then does not follow the fastest few drops flung off a splash (docs/performance.md).
  const bool spray_rule = limits && s_.spray_courant > 0;
  const bool closing_rule = limits && s_.courant_rule == SolverSettings::CourantRule::Closing;
  const double re2 = cl_.re * cl_.re;
  auto join = [](StepLimits a, const StepLimits& b) {
    a.bulk = std::max(a.bulk, b.bulk);
    a.spray = std::max(a.spray, b.spray);
    a.closing = std::max(a.closing, b.closing);
    a.vlo = a.vlo.cwiseMin(b.vlo);
    a.vhi = a.vhi.cwiseMax(b.vhi);
    return a;
  };
  // One pass; each block keeps its maxima in locals rather than joining a result per particle (the walls of a big
  // tank make the scan long). Maxima and minima do not depend on the order they are taken in, so the blocks may be
  // small and scheduled freely (the fluid's particles sit together in the cell-ordered arrays: large fixed blocks
  // put most of them on one core), and the accelerations are each particle's own sum in list order.
  return tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, p_.size(), 512), StepLimits{},
      [&](const tbb::blocked_range<std::size_t>& r, StepLimits lim) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
          if (closing_rule) {
            lim.vlo = lim.vlo.cwiseMin(p_.v[i]);
            lim.vhi = lim.vhi.cwiseMax(p_.v[i]);
          }
          if (!is_fluid(i)) continue;
          const bool listed = i + 1 < nl_.offset.size();
          if (limits && !closing_rule) {
            const bool spray = spray_rule && listed && nl_.count(i) == 0;
            double& m = spray ? lim.spray : lim.bulk;
            m = std::max(m, p_.v[i].norm());
          }
          const double mu_i = mu(i);
          const bool viscous = acc && mu_i > 0 && listed;
          if (!listed || !(viscous || closing_rule)) {
            if (acc) (*acc)[i] = g_;
            continue;
          }
          // The closing rate (sim/mps/pair_weights.h) and the viscous term (1/rho_i) sum mu_ij lap_ij (v_j - v_i),
          // mu_ij the harmonic mean across two fluids (interface_viscosity), in one pass over the list: the viscous
          // loop has each pair's position and velocity differences in hand (a second pass's loads of x_j and v_j
          // were 7 % of a 64k step, docs/performance.md); the maximum is the same bit for bit. Without viscosity
          // the rate has its own pass.
          if (closing_rule && !viscous) lim.closing = std::max(lim.closing, list_closing_rate<D>(i, p_.x, p_.v, nl_));
          const Vec vi = p_.v[i];
          Vec lap = Vec::Zero();
          if (viscous) {
            double rate = 0.0;
            for (auto k = nl_.begin(i); k < nl_.end(i); ++k) {
              const auto j = nl_.index[k];
              const Vec d = p_.x[j] - p_.x[i], dv = p_.v[j] - vi;
              const double r2 = closing_rule ? fold_closing_rate<D>(d, dv, rate) : d.squaredNorm();
              if (!is_fluid(j) && mats_[p_.material[j]].slip) continue;
              if (r2 >= re2) continue;
              // f = mu_ij / mu_i: exactly 1 within one fluid, so single-fluid results are unchanged bit for bit.
              const double f =
                  is_fluid(j) && p_.material[j] != p_.material[i] ? interface_viscosity(mu_i, mu(j)) / mu_i : 1.0;
              lap += (f * lap_visc_(std::sqrt(r2))) * dv;
            }
            if (closing_rule) lim.closing = std::max(lim.closing, rate);
          }
          if (acc) {
            Vec a = g_;
            if (viscous) a += (mu_i / rho(i)) * lap;
            (*acc)[i] = a;
          }
        }
        return lim;
      },
      join);
}

template <int D>
double MpsSolver<D>::dt_from(const StepLimits& sp) const {
  if (s_.dt_fixed > 0) return s_.dt_fixed;
  double numax = 0.0;
  for (const auto& m : mats_)
    if (!m.is_wall && m.density > 0) numax = std::max(numax, m.viscosity / m.density);
  double limit = std::numeric_limits<double>::infinity();
  for (const auto& f : forces_) limit = std::min(limit, f->max_dt(p_, l0_));
  double dt = s_.dt_max;
  const double vbulk = std::max(sp.bulk, s_.velocity_scale);
  if (s_.courant_rule == SolverSettings::CourantRule::Closing) {
    // Two particles not in each other's lists (farther apart than h) close by at most |v_i - v_j| dt, which the
    // velocities' box diagonal bounds: the cap keeps that within 2 absolute_courant l0. Where every velocity points
    // one way (a jet up a wall) it allows up to twice the step of absolute_courant l0 / |v|max.
    const double spread = p_.size() > 0 ? std::max((sp.vhi - sp.vlo).norm(), 2 * s_.velocity_scale) : 0.0;
    if (spread > 0) dt = std::min(dt, 2 * s_.absolute_courant * l0_ / spread);
    if (sp.closing > 0) dt = std::min(dt, s_.courant / sp.closing);
  } else {
    if (vbulk > 0) dt = std::min(dt, s_.courant * l0_ / vbulk);
    if (sp.spray > 0) dt = std::min(dt, s_.spray_courant * l0_ / sp.spray);
  }
  if (numax > 0) dt = std::min(dt, s_.diffusion_number * l0_ * l0_ / numax);
  return std::min(dt, limit);
}

template <int D>
double MpsSolver<D>::stable_dt() const {
  return dt_from(s_.dt_fixed > 0 ? StepLimits{} : scan(nullptr, true));
}

// Viscosity (standard Laplacian of velocity) and gravity, then temporary velocity and position.
// The neighbour lists are those of the previous step's temporary positions; distances use the current ones.
// dv_ holds the viscous + gravity accelerations already when ready (step_toward's scan computed them).
template <int D>
void MpsSolver<D>::explicit_step(double dt, bool ready) {
  if (!ready) {
    prepare_accelerations();
    scan(&dv_, false);
  }
  if (!forces_.empty()) {
    const ForceContext<D> ctx{p_, nl_, mats_, cn_, cl_, l0_, dt};
    for (auto& f : forces_) f->accelerate(ctx, dv_);
  }
  parallel_over(p_.size(), [&](std::size_t i) {
    if (!is_fluid(i)) return;
    p_.v[i] += dt * dv_[i];
    p_.x[i] += dt * p_.v[i];
  });
}

template <int D>
void MpsSolver<D>::prepare_accelerations() {
  // Every fluid particle's entry is written by scan and only those are read: no need to clear the ~200k walls'
  // entries of a big tank (three such passes a step were 2 % of a 64k step). Forces may add to any entry.
  if (forces_.empty()) dv_.resize(p_.size());
  else dv_.assign(p_.size(), Vec::Zero());
}

// Drops fluid particles that left the domain, and every few steps sorts all particles by grid cell.
template <int D>
void MpsSolver<D>::remove_and_reorder() {
  std::vector<char> keep(p_.size(), 1);
  removed_step_ = 0;
  std::size_t removed_marked = 0;
  remove_.resize(p_.size(), 0);
  for (std::size_t i = 0; i < p_.size(); ++i) {
    if (remove_[i]) { keep[i] = 0; ++removed_marked; continue; }
    if (leaves_domain(i)) { keep[i] = 0; ++removed_step_; }
  }
  removed_total_ += removed_step_ + removed_marked;
  if (removed_step_ + removed_marked == 0 && !need_reorder_ && (s_.reorder_interval <= 0 || steps_ % s_.reorder_interval != 0))
    return;
  NeighborGrid<D> g;
  g.build(p_.x, list_radius(), &keep);
  std::vector<std::uint32_t> order = g.cell_order();
  // Particles with non-finite positions are not gridded; keep them (at the end) so check() reports them.
  for (std::size_t i = 0; i < p_.size(); ++i)
    if (keep[i] && !p_.x[i].allFinite()) order.push_back(static_cast<std::uint32_t>(i));
  p_.gather(order);
  remove_.assign(p_.size(), 0);
  need_reorder_ = false;
}

template <int D>
double MpsSolver<D>::list_radius() const {
  return std::max({cn_.re, cg_.re, cl_.re, s_.list_radius * l0_});
}

template <int D>
void MpsSolver<D>::build_neighbors() {
  const double h = list_radius();
  // Only particles within reach of the fluid's bounding box take part in this step: this leaves most of a big
  // tank's walls out of the grid.
  std::vector<char> fluid(p_.size()), include(p_.size());
  Vec lo = Vec::Constant(std::numeric_limits<double>::max()), hi = -lo;
  for (std::size_t i = 0; i < p_.size(); ++i) {
    fluid[i] = is_fluid(i);
    if (fluid[i] && p_.x[i].allFinite()) { lo = lo.cwiseMin(p_.x[i]); hi = hi.cwiseMax(p_.x[i]); }
  }
  lo.array() -= 2.0 * h;
  hi.array() += 2.0 * h;
  parallel_over(p_.size(), [&](std::size_t i) {
    include[i] = fluid[i] || ((p_.x[i].array() >= lo.array()).all() && (p_.x[i].array() <= hi.array()).all());
  }, 4096);
  grid_.build(p_.x, h, &include);
  // Walls far from any fluid take no part in this step: skip their lists (most of a big tank).
  need_ = grid_.mark_near(p_.x, fluid);
  for (std::size_t i = 0; i < p_.size(); ++i)
    need_[i] = fluid[i] || (need_[i] && p_.type[i] == ParticleType::Wall);
  grid_.find_neighbors(p_.x, need_, h, nl_);
}

// Pairs closer than collision_distance that approach each other exchange momentum (restitution e);
// walls have infinite mass. Jacobi-style (old velocities), so the result does not depend on the order.
template <int D>
void MpsSolver<D>::collisions(double dt) {
  if (s_.collision_distance <= 0) return;
  const double dc = s_.collision_distance * l0_, dc2 = dc * dc;
  dv_.resize(p_.size());  // each fluid entry is written, only those are read
  parallel_over(p_.size(), [&](std::size_t i) {
    if (!is_fluid(i)) return;
    const double mi = rho(i);
    Vec dv = Vec::Zero();
    for (auto k = nl_.begin(i); k < nl_.end(i); ++k) {
      const auto j = nl_.index[k];
      const Vec d = p_.x[j] - p_.x[i];
      const double r2 = d.squaredNorm();
      if (r2 >= dc2 || r2 == 0.0) continue;
      const Vec nrm = d / std::sqrt(r2);
      const double approach = (p_.v[i] - p_.v[j]).dot(nrm);
      if (approach <= 0) continue;
      const double share = is_fluid(j) ? rho(j) / (mi + rho(j)) : 1.0;
      dv -= (1.0 + s_.restitution) * share * approach * nrm;
    }
    dv_[i] = dv;
  });
  parallel_over(p_.size(), [&](std::size_t i) {
    if (!is_fluid(i)) return;
    p_.v[i] += dv_[i];
    p_.x[i] += dt * dv_[i];
  });
}

template <int D>
void MpsSolver<D>::compute_number_density() {
  // number_density() with the pairs' weights kept: the PPE matrix and the pressure gradient use the same positions
  // and, where their radius is re too, the same weights (a square root and a division per pair each).
  const double re = cn_.re;
  pair_w_.resize(nl_.index.size());
  parallel_over(p_.size(), [&](std::size_t i) {
    p_.n[i] = need_[i] ? number_density<D>(i, p_.x, nl_, re, pair_w_.data()) : 0.0;
  });
}

template <int D>
void MpsSolver<D>::detect_surface() {
  surface_.assign(p_.size(), 1);
  const double beta_n0 = s_.surface_threshold * cn_.n0;
  const double re2 = cn_.re * cn_.re;
  parallel_over(p_.size(), [&](std::size_t i) {
    if (!need_[i] || p_.n[i] >= beta_n0) {
      surface_[i] = !need_[i];
      return;
    }
    bool aux = true;
    if (s_.surface_aux == SolverSettings::SurfaceAux::NeighbourCount) {
      std::size_t c = 0;
      for (auto k = nl_.begin(i); k < nl_.end(i); ++k)
        c += (p_.x[nl_.index[k]] - p_.x[i]).squaredNorm() < re2;
      aux = double(c) < s_.neighbour_count_ratio * cn_.count0;
    } else if (s_.surface_aux == SolverSettings::SurfaceAux::Centroid) {
      Vec m = Vec::Zero();
      double sw = 0.0;
      for (auto k = nl_.begin(i); k < nl_.end(i); ++k) {
        const Vec d = p_.x[nl_.index[k]] - p_.x[i];
        const double w = weight(d.norm(), cn_.re);
        m += w * d;
        sw += w;
      }
      aux = sw <= 0 || m.norm() / sw > s_.centroid_offset * l0_;
    }
    surface_[i] = aux;
  });
  exposed_ = surface_;
  for (std::size_t i = 0; i < p_.size(); ++i)
    if (surface_[i] && need_[i] && is_fluid(i) && mats_[p_.material[i]].gas) surface_[i] = 0;
  if (auto it = p_.scalars.find("surface"); it != p_.scalars.end())
    for (std::size_t i = 0; i < p_.size(); ++i) it->second[i] = surface_[i];
}

// A cluster of PPE unknowns with no Dirichlet neighbour makes A singular when there is no compressibility
// term: pin the member with the lowest number density to p = 0 (pressure is then defined up to that constant,
// which the gradient does not see).
template <int D>
void MpsSolver<D>::pin_isolated_clusters() {
  const std::size_t n = p_.size();
  std::vector<std::uint32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  const double re2 = cl_.re * cl_.re;
  std::vector<char> touches_dirichlet(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (!need_[i] || surface_[i] || !has_pressure(i)) continue;
    for (auto k = nl_.begin(i); k < nl_.end(i); ++k) {
      const auto j = nl_.index[k];
      if (!has_pressure(j) || (p_.x[j] - p_.x[i]).squaredNorm() >= re2) continue;
      if (surface_[j]) touches_dirichlet[i] = 1;
      else parent[find(static_cast<std::uint32_t>(i))] = find(j);
    }
  }
  std::vector<char> root_ok(n, 0);
  std::vector<std::int64_t> pin(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    if (!need_[i] || surface_[i] || !has_pressure(i)) continue;
    const auto r = find(static_cast<std::uint32_t>(i));
    root_ok[r] |= touches_dirichlet[i];
    if (pin[r] < 0 || p_.n[i] < p_.n[pin[r]]) pin[r] = static_cast<std::int64_t>(i);
  }
  for (std::size_t r = 0; r < n; ++r)
    if (pin[r] >= 0 && !root_ok[r]) surface_[pin[r]] = 1;
}

template <int D>
void MpsSolver<D>::assemble_ppe(double dt) {
  const std::size_t n = p_.size();
  if (s_.compressibility <= 0) pin_isolated_clusters();
  unknown_.assign(n, -1);
  row_particle_.clear();
  auto add_row = [&](std::size_t i) {
    if (unknown_[i] < 0 && need_[i] && !surface_[i] && has_pressure(i)) {
      unknown_[i] = static_cast<int>(row_particle_.size());
      row_particle_.push_back(static_cast<std::uint32_t>(i));
    }
  };
  if (projection()) {
    for (std::size_t i = 0; i < n; ++i) add_row(i);
    assemble_projection(dt);
    return;
  }
  // Rows in the neighbour grid's cell order: every neighbour list is in that order, so each row's columns come out
  // ascending as they are written (numbered by particle index, rows needed a sort that took a third of the
  // assembly once particles had moved between the arrays' cell-order sorts). Particles outside the grid (non-finite
  // positions, reported by check()) keep a row, after the others.
  for (const auto i : grid_.cell_order_view()) add_row(i);
  for (std::size_t i = 0; i < n; ++i) add_row(i);
  const std::size_t m = row_particle_.size();
  const double re2 = cl_.re * cl_.re;
  double rho_ref = 0.0;
  for (const auto& mat : mats_) rho_ref = std::max(rho_ref, mat.is_wall ? 0.0 : mat.density);
  // Row i of A p = b is -div((1/rho) grad p)_i + alpha p_i / dt^2 = src_i (src > 0 where the fluid is compressed,
  // so p > 0 there). PairMean: 1/rho_ij per pair (two_phase.h).
  // Own: single-phase MPS applied unchanged, -lap(p)/rho_i, scaled by rho_i/rho_ref to stay symmetric.
  const bool own = s_.ppe_density == SolverSettings::PpeDensity::Own;
  auto pair_rho = [&](std::size_t i, std::size_t j) {
    if (own) return rho_ref;
    const bool smooth = multi_density_ && !rho_s_.empty();
    return pair_density(is_fluid(i) ? (smooth ? rho_s_[i] : rho(i)) : 0.0,
                        is_fluid(j) ? (smooth ? rho_s_[j] : rho(j)) : 0.0, rho_ref);
  };
  auto row_scale = [&](std::size_t i) { return own && is_fluid(i) ? rho(i) / rho_ref : 1.0; };
  // One fluid density (or "own"): every pair's 1/rho_ij is 1/rho_ref, so the per-pair density lookups are skipped.
  const bool uniform_rho = own || !multi_density_;

  // Raw arrays in the pair loops: through the members the compiler must reload every vector's data pointer after
  // each store into the matrix (it cannot rule out aliasing), which made these loops load-bound.
  const Vec* x = p_.x.data();
  const ParticleType* type = p_.type.data();
  const int* unk = unknown_.data();
  const std::uint32_t* nidx = nl_.index.data();
  const std::uint32_t* noff = nl_.offset.data();
  // The standard Laplacian's coefficient is scale * w(r) for its own radius: the number density's weights when the
  // radii agree (3D by default), bit for bit. A pair then takes part where its weight is positive (r < re), which
  // the rows' count and fill below read from the weights instead of each neighbour's position.
  const double* lap_w =
      lap_ppe_.kind == LaplacianCoeff::Kind::KoshizukaOka1996 ? pair_weights(lap_ppe_.re) : nullptr;
  auto in_reach = [&](auto k, std::uint32_t j, const Vec& xi) {
    return lap_w ? lap_w[k] > 0.0 : (x[j] - xi).squaredNorm() < re2;
  };
  std::vector<int> count(m + 1, 0);
  parallel_over(m, [&](std::size_t r) {
    const auto i = row_particle_[r];
    const Vec xi = x[i];
    int c = 1;
    for (auto k = noff[i]; k < noff[i + 1]; ++k) {
      const auto j = nidx[k];
      c += unk[j] >= 0 && in_reach(k, j, xi);
    }
    count[r + 1] = c;
  }, 256);
  for (std::size_t r = 0; r < m; ++r) count[r + 1] += count[r];
  // Fill A's compressed arrays in place (symmetric: its CSR arrays are also its CSC arrays).
  A_.resize(static_cast<Eigen::Index>(m), static_cast<Eigen::Index>(m));  // keeps the value and index storage
  // Headroom: Eigen grows the storage to the exact count, which changes every step, and each fresh allocation is
  // paid again as a page fault per 4 kB written (at 64k particles these faults were most of the assembly's stores).
  if (A_.data().allocatedSize() < count[m]) A_.data().reserve(count[m] + count[m] / 4);
  A_.resizeNonZeros(count[m]);
  std::copy(count.begin(), count.end(), A_.outerIndexPtr());
  int* inner = A_.innerIndexPtr();
  double* values = A_.valuePtr();
  b_.resize(static_cast<Eigen::Index>(m));
  x_.resize(static_cast<Eigen::Index>(m));
  const double alpha = s_.compressibility / (dt * dt);
  const bool mixed = s_.source == SolverSettings::Source::TanakaMasunaga2010;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, m, 256), [&](const auto& range) {
    for (std::size_t r = range.begin(); r != range.end(); ++r) {
      const auto i = row_particle_[r];
      const Vec xi = x[i];
      const double scale = row_scale(i);
      double diag = alpha * scale;
      int* ip = inner + count[r];
      double* vp = values + count[r];
      const int row = static_cast<int>(r);
      int len = 0, below = 0;  // below: columns left of the diagonal
      int spare_i;             // where an entry without a column goes (no branch on the neighbour's kind)
      double spare_v;
      for (auto k = noff[i]; k < noff[i + 1]; ++k) {
        const auto j = nidx[k];
        if (type[j] == ParticleType::DummyWall || !in_reach(k, j, xi)) continue;
        const double lap = lap_w ? lap_ppe_.scale * lap_w[k] : lap_ppe_(std::sqrt((x[j] - xi).squaredNorm()));
        const double c = lap / (uniform_rho ? rho_ref : pair_rho(i, j));
        diag += c;
        // The columns ascend (rows and lists in cell order), so the diagonal's slot is the number of columns left
        // of it: those right of it go one slot further, and nothing moves afterwards.
        const int u = unk[j];
        const bool kept = u >= 0;
        const int slot = len + (u > row);
        *(kept ? ip + slot : &spare_i) = u;
        *(kept ? vp + slot : &spare_v) = -c;
        below += kept && u < row;
        len += kept;
      }
      ip[below] = row;
      vp[below] = diag;
      ++len;
      assert(len == count[r + 1] - count[r] && std::is_sorted(ip, ip + len));
      const double dn = (p_.n[i] - cn_.n0) / cn_.n0;
      double src;
      if (mixed) {
        // Tanaka & Masunaga (2010): -div(u*)/dt + gamma (n - n0)/(n0 dt^2). Here with n = n* (the temporary
        // positions') and the divergence weighted by 1 - gamma, as polymps does: the same to first order in dt,
        // since (n* - n^k)/n0 = -dt div(u*). (Kondo & Koshizuka 2011's source, which the issue also names, is made
        // of number densities only, over three time levels, as a public MPS code reads it; the paper was not at
        // hand to check. It is not built.)
        const double div = divergence<D>(i, p_.x, p_.v, nl_, cg_.re, cg_.n0, [](auto) { return true; });
        src = -(1.0 - s_.mixed_gamma) * div / dt + s_.mixed_gamma * dn / (dt * dt);
      } else {
        src = s_.relaxation * dn / (dt * dt);
      }
      b_[static_cast<Eigen::Index>(r)] = scale * src;
      x_[static_cast<Eigen::Index>(r)] = p_.p[i];  // warm start
    }
  });
}

template <int D>
SolveStats MpsSolver<D>::solve_ppe() {
  std::vector<std::uint32_t> keys(row_particle_.size());
  for (std::size_t r = 0; r < keys.size(); ++r) keys[r] = p_.id[row_particle_[r]];
  solver_->set_row_keys(keys.data(), keys.size());
  SolveStats st = solver_->solve(A_, b_, x_);
  for (std::size_t i = 0; i < p_.size(); ++i) p_.p[i] = 0.0;
  for (std::size_t r = 0; r < row_particle_.size(); ++r) {
    double v = x_[static_cast<Eigen::Index>(r)];
    if (s_.clamp_negative_pressure && v < 0) v = 0;
    p_.p[row_particle_[r]] = v;
  }
  return st;
}

template <int D>
void MpsSolver<D>::correct(double dt) {
  if (projection()) {
    correct_projection(dt);
    return;
  }
  const double* gradient_w = pair_weights(cg_.re);
  dv_.resize(p_.size());  // each fluid entry is written, only those are read
  parallel_over(p_.size(), [&](std::size_t i) {
    if (!is_fluid(i)) return;
    if (multi_density_ && s_.ppe_density == SolverSettings::PpeDensity::PairMean) {
      dv_[i] = -dt * two_phase_gradient<D>(i, p_, rho_s_, nl_, cg_.re, cg_.n0);
      return;
    }
    const Vec g = gradient_min<D>(i, p_.x, p_.p, nl_, cg_.re, cg_.n0, [&](auto j) { return has_pressure(j); },
                                  gradient_w);
    dv_[i] = -(dt / rho(i)) * g;
  });
  parallel_over(p_.size(), [&](std::size_t i) {
    if (!is_fluid(i)) return;
    p_.v[i] += dv_[i];
    p_.x[i] += dt * dv_[i];
  });
}

// Fickian particle shifting (Xu, Stansby & Laurence 2009, J. Comput. Phys. 228:6703; Lind et al. 2012,
// J. Comput. Phys. 231:1499): dx_i = -C l0^2 grad(n)_i / n0, grad(n)_i = sum_j re (x_j - x_i) / r^3 (the
// derivative of w = re/r - 1), at most 0.1 l0 per step. A position change only, the same for every density: it
// spreads particles that the projection lets close up (gas particles, whose small mass makes their
// divergence-free jitter large, pair up to 0.01 l0 without it) and is zero on a regular lattice. Particles on or
// next to the free surface are not shifted (grad n there points into the liquid and would push them out).
template <int D>
void MpsSolver<D>::shift_particles() {
  if (s_.shifting <= 0) return;
  const double re = cn_.re, re2 = re * re, cap = 0.1 * l0_, k = s_.shifting * l0_ * l0_ / cn_.n0;
  dv_.assign(p_.size(), Vec::Zero());
  parallel_over(p_.size(), [&](std::size_t i) {
    if (!is_fluid(i) || exposed_[i]) return;
    Vec g = Vec::Zero();
    for (auto q = nl_.begin(i); q < nl_.end(i); ++q) {
      const auto j = nl_.index[q];
      const Vec d = p_.x[j] - p_.x[i];
      const double r2 = d.squaredNorm();
      if (r2 >= re2) continue;
      if (exposed_[j] && is_fluid(j)) return;
      const double r = std::max(std::sqrt(r2), 0.05 * l0_);
      g += (re / (r * r * r)) * d;
    }
    Vec dx = -k * g;
    const double len = dx.norm();
    if (len > cap) dx *= cap / len;
    dv_[i] = dx;
  });
  parallel_over(p_.size(), [&](std::size_t i) {
    if (is_fluid(i)) p_.x[i] += dv_[i];
  });
}

template <int D>
std::size_t MpsSolver<D>::apply_wall_guards() {
  if (guards_.empty()) return 0;
  std::vector<char> hit(p_.size(), 0);
  parallel_over(p_.size(), [&](std::size_t i) {
    if (!is_fluid(i) || !p_.x[i].allFinite()) return;
    Vec& x = p_.x[i];
    Vec& v = p_.v[i];
    for (const auto& g : guards_) {
      if (g.kind == WallGuard::Kind::Tank) {
        if (g.open_top && x[1] > g.max[1]) continue;  // above the rim of an open tank: no wall there
        for (int d = 0; d < D; ++d) {
          if (x[d] < g.min[d]) { x[d] = g.min[d]; v[d] = std::max(v[d], 0.0); hit[i] = 1; }
          const bool open = d == 1 && g.open_top;
          if (!open && x[d] > g.max[d]) { x[d] = g.max[d]; v[d] = std::min(v[d], 0.0); hit[i] = 1; }
        }
      } else {
        bool inside = true;
        for (int d = 0; d < D; ++d) inside = inside && x[d] > g.min[d] && x[d] < g.max[d];
        if (!inside) continue;
        int best = 0;
        double depth = std::numeric_limits<double>::max(), face = 0, sign = 0;
        for (int d = 0; d < D; ++d) {
          if (x[d] - g.min[d] < depth) { depth = x[d] - g.min[d]; best = d; face = g.min[d]; sign = -1; }
          if (g.max[d] - x[d] < depth) { depth = g.max[d] - x[d]; best = d; face = g.max[d]; sign = 1; }
        }
        x[best] = face;
        v[best] = sign > 0 ? std::max(v[best], 0.0) : std::min(v[best], 0.0);
        hit[i] = 1;
      }
    }
  });
  return static_cast<std::size_t>(std::count(hit.begin(), hit.end(), 1));
}

template <int D>
void MpsSolver<D>::check(double dt) const {
  // A parallel scan first: almost every step has nothing to report.
  const bool any_bad = reduce_over(
      p_.size(), false,
      [&](std::size_t i) {
        return is_fluid(i) && (!p_.x[i].allFinite() || !p_.v[i].allFinite() || !std::isfinite(p_.p[i]) ||
                               p_.v[i].norm() > s_.max_velocity);
      },
      [](bool a, bool b) { return a || b; });
  if (!any_bad) return;
  std::vector<std::size_t> bad;
  std::string what;
  for (std::size_t i = 0; i < p_.size() && bad.size() < 5; ++i) {
    if (!is_fluid(i)) continue;
    if (!p_.x[i].allFinite() || !p_.v[i].allFinite() || !std::isfinite(p_.p[i])) {
      if (what.empty()) what = "non-finite position, velocity or pressure (NaN/inf)";
      bad.push_back(i);
    }
  }
  if (bad.empty())
    for (std::size_t i = 0; i < p_.size() && bad.size() < 5; ++i)
      if (is_fluid(i) && p_.v[i].norm() > s_.max_velocity) {
        what = fmt::format("speed above the physical bound {:.3g} m/s", s_.max_velocity);
        bad.push_back(i);
      }
  if (bad.empty()) return;
  std::string who;
  for (auto i : bad) {
    who += fmt::format(" id {} at (", p_.id[i]);
    for (int k = 0; k < D; ++k) who += fmt::format("{}{:.4g}", k ? ", " : "", p_.x[i][k]);
    who += fmt::format(") |v| = {:.4g} m/s, p = {:.4g} Pa;", p_.v[i].norm(), p_.p[i]);
  }
  throw DivergenceError(fmt::format("step {}, t = {:.6g} s, dt = {:.3g} s: {}:{} (Courant number C = {:.3g})",
                                    steps_ + 1, time_ + dt, dt, what, who,
                                    dt * s_.max_velocity / l0_));
}

template <int D>
double MpsSolver<D>::kinetic_energy() const {
  const double e = reduce_over(
      p_.size(), 0.0, [&](std::size_t i) { return is_fluid(i) ? 0.5 * rho(i) * p_.v[i].squaredNorm() : 0.0; },
      std::plus<double>());
  return e * std::pow(l0_, D);
}

template <int D>
StepStats MpsSolver<D>::step(double dt) {
  return step_from(dt, false, Clock::now(), 0.0);
}

template <int D>
StepStats MpsSolver<D>::step_toward(double left) {
  // Equal steps: MPS turns the number-density error left by the previous step into pressure through 1/dt^2, so a
  // sudden short step (to land on a frame time) would become a velocity spike. The interval is cut into equal steps
  // no longer than the stable one, recomputed every step. The scan that finds the stable step also computes the
  // viscous accelerations of the step (one read of the lists' positions and velocities for both).
  const auto t_begin = Clock::now();
  prepare_accelerations();
  const double dt_stable = dt_from(scan(&dv_, s_.dt_fixed <= 0));  // a fixed step needs no limits
  if (!(dt_stable > 0) || !std::isfinite(dt_stable))  // an infinite speed or rate: no step would ever end
    throw DivergenceError(fmt::format("step {}, t = {:.6g} s: the stable time step is {:g} s (a non-finite velocity?)",
                                      steps_ + 1, time_, dt_stable));
  const double k = std::ceil(left / dt_stable - 1e-9);
  const double dt = k <= 1.0 ? left : left / k;
  return step_from(dt, true, t_begin, since(t_begin));
}

template <int D>
StepStats MpsSolver<D>::step_from(double dt, bool ready, Clock::time_point t_begin, double t_scan) {
  StepStats st;
  st.dt = dt;
  st.ke_begin = kinetic_energy();
  auto t = Clock::now();
  explicit_step(dt, ready);
  st.t_explicit = t_scan + since(t);

  t = Clock::now();
  remove_and_reorder();
  st.removed = removed_step_;
  build_neighbors();
  st.t_neighbors = since(t);

  t = Clock::now();
  collisions(dt);
  compute_number_density();
  detect_surface();
  st.t_density = since(t);

  if (multi_density_ && s_.ppe_density == SolverSettings::PpeDensity::PairMean)
    smoothed_density<D>(p_, mats_, need_, nl_, cn_.re, rho_s_, s_.density_smoothing_self);
  st.ke_star = kinetic_energy();
  t = Clock::now();
  assemble_ppe(dt);
  st.t_assembly = since(t);
  st.unknowns = row_particle_.size();
  st.nonzeros = static_cast<std::size_t>(A_.nonZeros());

  t = Clock::now();
  st.solve = solve_ppe();
  st.t_solve = since(t);
  if (!st.solve.converged)
    throw DivergenceError(fmt::format(
        "step {}, t = {:.6g} s, dt = {:.3g} s: pressure Poisson equation did not converge ({} unknowns, {} "
        "iterations, relative residual {:.3g}, solver {})",
        steps_ + 1, time_ + dt, dt, st.unknowns, st.solve.iterations, st.solve.residual, solver_->name()));

  t = Clock::now();
  correct(dt);
  st.ke_end = kinetic_energy();
  shift_particles();
  st.guarded = apply_wall_guards();
  check(dt);
  st.t_correct = since(t);

  struct Counts {
    std::size_t fluid = 0, walls = 0, surface = 0;
    double vmax = 0.0;
  };
  const Counts c = reduce_over(
      p_.size(), Counts{},
      [&](std::size_t i) {
        Counts k;
        if (is_fluid(i)) { k.fluid = 1; k.vmax = p_.v[i].norm(); }
        else if (need_[i]) k.walls = 1;
        k.surface = need_[i] && surface_[i];
        return k;
      },
      [](Counts a, const Counts& b) {
        a.fluid += b.fluid;
        a.walls += b.walls;
        a.surface += b.surface;
        a.vmax = std::max(a.vmax, b.vmax);
        return a;
      });
  st.fluid = c.fluid;
  st.active_walls = c.walls;
  st.surface = c.surface;
  st.vmax = c.vmax;
  if (removed_step_ > 0 && removed_step_ * 10 > st.fluid + removed_step_)
    throw DivergenceError(fmt::format("step {}, t = {:.6g} s: {} of {} fluid particles left the domain in one step",
                                      steps_ + 1, time_ + dt, removed_step_, st.fluid + removed_step_));
  time_ += dt;
  ++steps_;
  for (auto& f : forces_) f->after_step(*this);
  st.t_step = since(t_begin);
  return st;
}

template class MpsSolver<2>;
template class MpsSolver<3>;

}  // namespace mpsfx::mps
