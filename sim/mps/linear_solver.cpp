#include "sim/mps/linear_solver.h"

#include <dlfcn.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <vector>

#include <Eigen/CholmodSupport>
#include <Eigen/IterativeLinearSolvers>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

namespace mpsfx::mps {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

double relative_residual(const SparseMatrix& A, const Eigen::VectorXd& b, const Eigen::VectorXd& x) {
  const double nb = b.norm();
  return nb > 0 ? (A * x - b).norm() / nb : (A * x).norm();
}

// The CG's vector operations on TBB's threads in fixed blocks of rows: each block's partial sum (Eigen's own
// vectorised sum over the block) is kept and the blocks are added in order, so every dot product, and with it every
// iterate, is the same on any thread count.
constexpr Eigen::Index kBlock = 1024;

template <class F>
void for_blocks(Eigen::Index n, F&& f) {
  const Eigen::Index nb = (n + kBlock - 1) / kBlock;
  tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, nb, 1), [&](const auto& r) {
    for (Eigen::Index b = r.begin(); b != r.end(); ++b) f(b * kBlock, std::min(n, (b + 1) * kBlock) - b * kBlock);
  });
}

// sum over the blocks of f(begin, length), in block order.
template <class F>
double sum_blocks(Eigen::Index n, F&& f) {
  const std::size_t nb = static_cast<std::size_t>((n + kBlock - 1) / kBlock);
  std::array<double, 512> local;  // up to 512k unknowns without an allocation
  std::vector<double> heap(nb > local.size() ? nb : 0);
  double* part = nb > local.size() ? heap.data() : local.data();
  for_blocks(n, [&](Eigen::Index b0, Eigen::Index len) { part[b0 / kBlock] = f(b0, len); });
  double s = 0.0;
  for (std::size_t b = 0; b < nb; ++b) s += part[b];
  return s;
}

double dot(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  return sum_blocks(a.size(), [&](Eigen::Index b0, Eigen::Index len) { return a.segment(b0, len).dot(b.segment(b0, len)); });
}

// q = A p for the rows b0 .. b0+len-1. A is symmetric with both triangles stored, so its compressed columns are also
// its rows. Four partial sums per row (entries q mod 4), added as (s0 + s1) + (s2 + s3): one running sum made each
// entry wait for the previous addition (a PPE row holds ~30 entries).
void product_rows(const SparseMatrix& A, const Eigen::VectorXd& p, Eigen::VectorXd& q, Eigen::Index b0,
                  Eigen::Index len) {
  const int* outer = A.outerIndexPtr();
  const int* inner = A.innerIndexPtr();
  const double* val = A.valuePtr();
  for (Eigen::Index i = b0; i < b0 + len; ++i) {
    double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
    int k = outer[i];
    const int end = outer[i + 1];
    for (; k + 4 <= end; k += 4) {
      s0 += val[k] * p[inner[k]];
      s1 += val[k + 1] * p[inner[k + 1]];
      s2 += val[k + 2] * p[inner[k + 2]];
      s3 += val[k + 3] * p[inner[k + 3]];
    }
    if (k < end) s0 += val[k] * p[inner[k]];
    if (k + 1 < end) s1 += val[k + 1] * p[inner[k + 1]];
    if (k + 2 < end) s2 += val[k + 2] * p[inner[k + 2]];
    q[i] = (s0 + s1) + (s2 + s3);
  }
}

// D^-1 of A's diagonal, 1 where a diagonal entry is 0.
Eigen::VectorXd inverse_diagonal(const SparseMatrix& A) {
  const Eigen::VectorXd d = A.diagonal();
  return (d.array() != 0.0).select(d.cwiseInverse(), 1.0);
}

// Preconditioners: compute(A) for each system, then apply(r, z): z = M^-1 r, returning r . z (block sums as above).
class JacobiPreconditioner {
public:
  bool compute(const SparseMatrix& A) {
    inv_ = inverse_diagonal(A);
    return true;
  }
  double apply(const Eigen::VectorXd& r, Eigen::VectorXd& z) const {
    return sum_blocks(r.size(), [&](Eigen::Index b0, Eigen::Index len) {
      z.segment(b0, len) = inv_.segment(b0, len).cwiseProduct(r.segment(b0, len));
      return r.segment(b0, len).dot(z.segment(b0, len));
    });
  }

private:
  Eigen::VectorXd inv_;
};

// Ordering: the particles are already sorted by cell, which is a good bandwidth-reducing order, so the
// incomplete factorisation keeps it (NaturalOrdering) instead of paying for AMD every step. Its triangular solves
// are serial (Eigen's).
class IcPreconditioner {
public:
  bool compute(const SparseMatrix& A) {
    ic_.compute(A);
    return ic_.info() == Eigen::Success;
  }
  double apply(const Eigen::VectorXd& r, Eigen::VectorXd& z) const {
    z = ic_.solve(r);
    return dot(r, z);
  }

private:
  Eigen::IncompleteCholesky<double, Eigen::Lower, Eigen::NaturalOrdering<int>> ic_;
};

// Preconditioned conjugate gradients: the algorithm, the stopping rule (|r|^2 < max(tol^2 |b|^2, the smallest
// normal double)) and the iteration count of Eigen's ConjugateGradient, with the product, the dot products and the
// vector updates on TBB's threads (Eigen runs all but a product serially; at 64k unknowns those serial passes were
// a tenth of the dam break's step, the second core waiting). Warm-started from x. Same iterates on any thread count.
template <class Preconditioner>
class ParallelCg final : public LinearSolver {
public:
  ParallelCg(std::string name, double tol, int maxit) : name_(std::move(name)), tol_(tol), maxit_(maxit) {}
  SolveStats solve(const SparseMatrix& A, const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    SolveStats s;
    const Eigen::Index n = A.rows();
    if (n == 0) return s;
    auto t0 = Clock::now();
    const bool ok = pre_.compute(A);
    s.factor_seconds = seconds_since(t0);
    if (!ok) {
      s.converged = false;
      s.residual = relative_residual(A, b, x);
      return s;
    }
    t0 = Clock::now();
    r_.resize(n);
    q_.resize(n);
    z_.resize(n);
    p_.resize(n);
    const double b2 = dot(b, b);
    if (b2 == 0.0) {
      x.setZero();
      s.solve_seconds = seconds_since(t0);
      return s;
    }
    const double threshold = std::max(tol_ * tol_ * b2, std::numeric_limits<double>::min());
    double r2 = sum_blocks(n, [&](Eigen::Index b0, Eigen::Index len) {
      product_rows(A, x, q_, b0, len);
      r_.segment(b0, len) = b.segment(b0, len) - q_.segment(b0, len);
      return r_.segment(b0, len).squaredNorm();
    });
    int it = 0;
    if (r2 >= threshold) {
      double rz = pre_.apply(r_, p_);
      const int maxit = maxit_ > 0 ? maxit_ : static_cast<int>(2 * n);
      while (it < maxit) {
        const double pq = sum_blocks(n, [&](Eigen::Index b0, Eigen::Index len) {
          product_rows(A, p_, q_, b0, len);
          return p_.segment(b0, len).dot(q_.segment(b0, len));
        });
        const double alpha = rz / pq;
        r2 = sum_blocks(n, [&](Eigen::Index b0, Eigen::Index len) {
          x.segment(b0, len) += alpha * p_.segment(b0, len);
          r_.segment(b0, len) -= alpha * q_.segment(b0, len);
          return r_.segment(b0, len).squaredNorm();
        });
        if (r2 < threshold) break;
        const double rz_old = rz;
        rz = pre_.apply(r_, z_);
        const double beta = rz / rz_old;
        for_blocks(n, [&](Eigen::Index b0, Eigen::Index len) {
          p_.segment(b0, len) = z_.segment(b0, len) + beta * p_.segment(b0, len);
        });
        ++it;
      }
    }
    s.solve_seconds = seconds_since(t0);
    s.iterations = it;
    s.residual = std::sqrt(r2 / b2);
    s.converged = s.residual <= tol_ && x.allFinite();
    return s;
  }
  std::string name() const override { return name_; }
  void set_row_keys(const std::uint32_t* keys, std::size_t n) override {
    if constexpr (requires(Preconditioner& p) { p.set_row_keys(keys, n); }) pre_.set_row_keys(keys, n);
  }

private:
  std::string name_;
  double tol_;
  int maxit_;
  Preconditioner pre_;
  Eigen::VectorXd r_, q_, z_, p_;
};

// CHOLMOD 3.0 (SuiteSparse 5.12, Debian 12) opens OpenMP teams with a fixed num_threads clause inside its
// supernodal numeric factorisation, even for supernodes of a few columns. On the bubble's systems (~900
// unknowns, two factorisations a step) starting those teams and waking their threads through futexes took a third
// of the stepping time (0.05 s of scenes/bubble.json: 9.6 s stepping, 1.8 s of it system time; with OpenMP teams
// of one 6.4 s, results identical; bench_sim BM_BubbleStep). Our threading is TBB, so OpenMP runs one thread for
// the whole process: omp_set_num_threads(1) and omp_set_max_active_levels(0), looked up at run time (libgomp
// comes with CHOLMOD; where it does not, nothing is called).
void serialise_openmp() {
  static const bool done = [] {
    using SetInt = void (*)(int);
    if (auto f = reinterpret_cast<SetInt>(dlsym(RTLD_DEFAULT, "omp_set_num_threads"))) f(1);
    if (auto f = reinterpret_cast<SetInt>(dlsym(RTLD_DEFAULT, "omp_set_max_active_levels"))) f(0);
    return true;
  }();
  (void)done;
}

// A CHOLMOD LLT of a matrix whose pattern may change between calls: the analysis (fill-reducing ordering,
// symbolic factorisation) is redone only when the pattern differs from the last one analysed.
template <class Llt = Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower>>
class CholmodFactor {
public:
  CholmodFactor() { serialise_openmp(); }
  bool factorize(const SparseMatrix& A) {
    if (!same_pattern(A)) {
      llt_.analyzePattern(A);
      outer_.assign(A.outerIndexPtr(), A.outerIndexPtr() + A.outerSize() + 1);
      inner_.assign(A.innerIndexPtr(), A.innerIndexPtr() + A.nonZeros());
    }
    llt_.factorize(A);
    return llt_.info() == Eigen::Success;
  }
  template <class Rhs> Eigen::VectorXd solve(const Rhs& b) const { return llt_.solve(b); }
  Eigen::ComputationInfo info() const { return llt_.info(); }

private:
  bool same_pattern(const SparseMatrix& A) const {
    return A.isCompressed() && outer_.size() == std::size_t(A.outerSize() + 1) &&
           inner_.size() == std::size_t(A.nonZeros()) &&
           std::equal(outer_.begin(), outer_.end(), A.outerIndexPtr()) &&
           std::equal(inner_.begin(), inner_.end(), A.innerIndexPtr());
  }
  Llt llt_;
  std::vector<int> outer_, inner_;  // the pattern llt_ was analysed for
};

// Two-level additive preconditioner M^-1 = D^-1 + P Ac^-1 P^T: Jacobi on the fine level plus an exact solve on
// a coarse space of plain aggregates (P piecewise constant, Ac = P^T A P), after the aggregation of Vanek, Mandel
// & Brezina (1996, Computing 56:179): (1) every row whose neighbours are all still free makes an aggregate of
// itself and them; (2) each free row joins the aggregate of its strongest neighbour from step 1; (3) rows left
// (no aggregated neighbour) make aggregates of themselves and their free neighbours. Jacobi alone removes only
// the error that varies from particle to particle; the error smooth over many particles is what made the CG
// iteration count grow with resolution, and the coarse solve removes it. The greedy aggregation runs serially in
// row order and Ac's rows are each summed in one order, so the preconditioner does not depend on the thread count.
// Ac is SPD when A is (P has full column rank); CHOLMOD factorises it. The matrix changes every step, but slowly:
// given the rows' keys (set_row_keys: the particle ids), the coarse level is rebuilt every kRefresh solves and
// reused in between (a fixed SPD preconditioner for each solve, so CG stays exact; only its quality ages).
class AggregationPreconditioner {
public:
  // Row keys (the particles' ids) of the next systems; empty: none.
  void set_row_keys(const std::uint32_t* keys, std::size_t n) { keys_.assign(keys, keys + n); }
  bool compute(const SparseMatrix& A) {
    inv_ = inverse_diagonal(A);
    const bool keyed = keys_.size() == std::size_t(A.rows());
    if (keyed && age_ > 0 && age_ < kRefresh) {
      // The coarse level of an earlier system, its aggregates found again through the rows' keys. A row whose
      // particle was in none (new to the system) joins the aggregate of its strongest neighbour that was (a row
      // left out of every aggregate spoils the coarse correction around it: half the rows left out took 155
      // iterations where Jacobi takes 90); one with no such neighbour gets no coarse correction, and an aggregate
      // whose particles all left gets no residual. M stays SPD: D^-1 plus a positive semi-definite term.
      agg_.resize(keys_.size());
      for (std::size_t r = 0; r < keys_.size(); ++r) agg_[r] = keys_[r] < label_.size() ? label_[keys_[r]] : -1;
      join_strongest_neighbour(A, agg_);
      members_of(agg_, nc_, start_, members_);
      ++age_;
      return ok_;
    }
    nc_ = aggregate(A, agg_);
    Ac_ = coarse_matrix(A, agg_, nc_);
    ok_ = coarse_.factorize(Ac_);
    age_ = 0;
    if (keyed) {
      label_.assign(*std::max_element(keys_.begin(), keys_.end()) + 1, -1);
      for (std::size_t r = 0; r < keys_.size(); ++r) label_[keys_[r]] = agg_[r];
      age_ = 1;
    }
    members_of(agg_, nc_, start_, members_);
    return ok_;
  }
  // z = D^-1 r + P Ac^-1 P^T r; returns r . z. P^T r sums each aggregate's rows in row order (one aggregate per
  // task), so it does not depend on the thread count.
  double apply(const Eigen::VectorXd& r, Eigen::VectorXd& z) const {
    rc_.resize(nc_);
    tbb::parallel_for(tbb::blocked_range<int>(0, nc_, 64), [&](const auto& range) {
      for (int c = range.begin(); c != range.end(); ++c) {
        double sum = 0.0;
        for (int k = start_[c]; k < start_[c + 1]; ++k) sum += r[members_[k]];
        rc_[c] = sum;
      }
    });
    ec_ = coarse_.solve(rc_);
    const int* agg = agg_.data();
    return sum_blocks(r.size(), [&](Eigen::Index b0, Eigen::Index len) {
      for (Eigen::Index i = b0; i < b0 + len; ++i) z[i] = inv_[i] * r[i] + (agg[i] >= 0 ? ec_[agg[i]] : 0.0);
      return r.segment(b0, len).dot(z.segment(b0, len));
    });
  }

private:
  // The rows of each aggregate in ascending order: members[start[c] .. start[c+1]) (rows without one left out).
  static void members_of(const std::vector<int>& agg, int nc, std::vector<int>& start, std::vector<int>& members) {
    start.assign(static_cast<std::size_t>(nc) + 1, 0);
    for (const int a : agg)
      if (a >= 0) ++start[a + 1];
    for (int c = 0; c < nc; ++c) start[c + 1] += start[c];
    members.resize(static_cast<std::size_t>(start[nc]));
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (int i = 0; i < static_cast<int>(agg.size()); ++i)
      if (agg[i] >= 0) members[fill[agg[i]]++] = i;
  }
  // Every row without an aggregate (agg < 0) joins the aggregate of its strongest neighbour that had one before
  // this pass (so joins do not chain); rows with no such neighbour stay at -1.
  static void join_strongest_neighbour(const SparseMatrix& A, std::vector<int>& agg) {
    const int n = static_cast<int>(A.rows());
    const int* outer = A.outerIndexPtr();
    const int* inner = A.innerIndexPtr();
    const double* val = A.valuePtr();
    const std::vector<int> before(agg);
    tbb::parallel_for(tbb::blocked_range<int>(0, n, 1024), [&](const auto& range) {  // rows are independent
      for (int i = range.begin(); i != range.end(); ++i) {
        if (before[i] >= 0) continue;
        double best = 0.0;
        for (int q = outer[i]; q < outer[i + 1]; ++q) {
          const int j = inner[q];
          if (j != i && before[j] >= 0 && std::abs(val[q]) > best) { best = std::abs(val[q]); agg[i] = before[j]; }
        }
      }
    });
  }
  static int aggregate(const SparseMatrix& A, std::vector<int>& agg) {
    const int n = static_cast<int>(A.rows());
    const int* outer = A.outerIndexPtr();
    const int* inner = A.innerIndexPtr();
    agg.assign(n, -1);
    int nc = 0;
    for (int i = 0; i < n; ++i) {  // (1) seeds with all neighbours free
      bool free = agg[i] < 0;
      for (int q = outer[i]; free && q < outer[i + 1]; ++q) free = agg[inner[q]] < 0;
      if (!free) continue;
      agg[i] = nc;
      for (int q = outer[i]; q < outer[i + 1]; ++q) agg[inner[q]] = nc;
      ++nc;
    }
    join_strongest_neighbour(A, agg);  // (2)
    for (int i = 0; i < n; ++i) {  // (3) what is left
      if (agg[i] >= 0) continue;
      agg[i] = nc;
      for (int q = outer[i]; q < outer[i + 1]; ++q)
        if (agg[inner[q]] < 0) agg[inner[q]] = nc;
      ++nc;
    }
    return nc;
  }
  // Ac = P^T A P: row I sums the rows of its members (in row order), each entry into column agg(j). Rows of Ac
  // are independent, so they are built in parallel; each is summed in the same order on any thread count.
  static SparseMatrix coarse_matrix(const SparseMatrix& A, const std::vector<int>& agg, int nc) {
    const int* outer = A.outerIndexPtr();
    const int* inner = A.innerIndexPtr();
    const double* val = A.valuePtr();
    std::vector<int> start, members;
    members_of(agg, nc, start, members);
    std::vector<std::vector<std::pair<int, double>>> rows(nc);
    tbb::enumerable_thread_specific<std::vector<int>> slots([nc] { return std::vector<int>(nc, -1); });
    tbb::parallel_for(tbb::blocked_range<int>(0, nc, 16), [&](const auto& range) {
      std::vector<int>& slot = slots.local();
      for (int c = range.begin(); c != range.end(); ++c) {
        auto& row = rows[c];
        for (int k = start[c]; k < start[c + 1]; ++k) {
          const int i = members[k];
          for (int q = outer[i]; q < outer[i + 1]; ++q) {
            const int J = agg[inner[q]];
            if (slot[J] < 0) { slot[J] = static_cast<int>(row.size()); row.emplace_back(J, 0.0); }
            row[slot[J]].second += val[q];
          }
        }
        for (const auto& e : row) slot[e.first] = -1;
        std::sort(row.begin(), row.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
      }
    });
    SparseMatrix Ac(nc, nc);
    std::size_t nnz = 0;
    for (const auto& row : rows) nnz += row.size();
    Ac.resizeNonZeros(static_cast<Eigen::Index>(nnz));
    int* ao = Ac.outerIndexPtr();
    int* ai = Ac.innerIndexPtr();
    double* av = Ac.valuePtr();
    ao[0] = 0;
    for (int c = 0, k = 0; c < nc; ++c) {
      for (const auto& e : rows[c]) { ai[k] = e.first; av[k] = e.second; ++k; }
      ao[c + 1] = static_cast<int>(ao[c] + rows[c].size());
    }
    return Ac;
  }

  Eigen::VectorXd inv_;
  std::vector<int> agg_;
  int nc_ = 0;
  std::vector<int> start_, members_;  // members_of(agg_)
  SparseMatrix Ac_;
  mutable Eigen::VectorXd rc_, ec_;
  // Keyed systems (a time series of PPEs on moving particles) rebuild the coarse level every kRefresh solves and
  // reuse it in between: its setup (aggregation, A_c, factorisation) costs as much as ~15 CG iterations at 64k.
  // 64k dam break, first 0.5 s (2026-12-17): rebuilt every solve 16.2 iterations and 67 ms a step (setup 30 ms),
  // every 10th 17.3 and 50 ms, every 20th 18.5 and 50 ms; Jacobi 54.8 and 116 ms.
  static constexpr int kRefresh = 10;
  std::vector<std::uint32_t> keys_;
  std::vector<int> label_;  // aggregate of each key at the last rebuild, or -1
  int age_ = 0;             // solves since the last rebuild (0: none yet or not keyed)
  // Coarse systems of ~10^3 unknowns: the simplicial factorisation is faster to compute and to solve with than
  // the supernodal one there (64k dam break, 1290 coarse unknowns: factor 13.5 vs 16.6 ms, solve 0.20 vs 0.46 ms).
  CholmodFactor<Eigen::CholmodSimplicialLLT<SparseMatrix, Eigen::Lower>> coarse_;
  bool ok_ = true;
};

class Cholmod final : public LinearSolver {
public:
  SolveStats solve(const SparseMatrix& A, const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    SolveStats s;
    if (A.rows() == 0) return s;
    auto t0 = Clock::now();
    // The sparsity pattern changes every step (particles move); a second matrix of the same pattern in one step
    // (the projection's density correction) is only factorised (CholmodFactor).
    const bool ok = llt_.factorize(A);
    s.factor_seconds = seconds_since(t0);
    if (!ok) {
      s.converged = false;
      return s;
    }
    t0 = Clock::now();
    x = llt_.solve(b);
    s.solve_seconds = seconds_since(t0);
    s.residual = relative_residual(A, b, x);
    s.converged = llt_.info() == Eigen::Success && x.allFinite();
    return s;
  }
  std::string name() const override { return "cholmod"; }
  bool direct() const override { return true; }

private:
  CholmodFactor<> llt_;
};

}  // namespace

std::unique_ptr<LinearSolver> make_linear_solver(const std::string& name, double tol, int maxit) {
  if (name == "iccg") return std::make_unique<ParallelCg<IcPreconditioner>>(name, tol, maxit);
  if (name == "cg_jacobi") return std::make_unique<ParallelCg<JacobiPreconditioner>>(name, tol, maxit);
  if (name == "cg_aggregation") return std::make_unique<ParallelCg<AggregationPreconditioner>>(name, tol, maxit);
  if (name == "cholmod") return std::make_unique<Cholmod>();
  throw std::invalid_argument("unknown linear solver: " + name);
}

}  // namespace mpsfx::mps
