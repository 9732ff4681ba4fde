#include "sim/mps/linear_solver.h"

#include <dlfcn.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <numeric>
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

}  // namespace

class ParallelSpmv;
}  // namespace mpsfx::mps

namespace Eigen::internal {
template <>
struct traits<mpsfx::mps::ParallelSpmv> : public traits<mpsfx::mps::SparseMatrix> {};
}  // namespace Eigen::internal

namespace mpsfx::mps {

// A's product with a vector, row-parallel (TBB): Eigen's own sparse product is serial unless Eigen is built with
// OpenMP, whose barriers cost more than the product on shared cores (docs/performance.md). A is symmetric with both
// triangles stored, so its compressed columns are also its rows; each row is summed by one thread in a fixed order,
// so the product does not depend on the thread count. Four partial sums per row (entries q mod 4), added as
// (s0 + s1) + (s2 + s3): one running sum made each entry wait for the previous addition (a PPE row holds ~30
// entries), which bound the product by the adder's latency.
class ParallelSpmv : public Eigen::EigenBase<ParallelSpmv> {
public:
  using Scalar = double;
  using RealScalar = double;
  using StorageIndex = int;
  enum { ColsAtCompileTime = Eigen::Dynamic, MaxColsAtCompileTime = Eigen::Dynamic, IsRowMajor = false };
  explicit ParallelSpmv(const SparseMatrix& A) : A_(&A) {}
  Eigen::Index rows() const { return A_->rows(); }
  Eigen::Index cols() const { return A_->cols(); }
  const SparseMatrix& matrix() const { return *A_; }
  template <class Rhs>
  Eigen::Product<ParallelSpmv, Rhs, Eigen::AliasFreeProduct> operator*(const Eigen::MatrixBase<Rhs>& x) const {
    return Eigen::Product<ParallelSpmv, Rhs, Eigen::AliasFreeProduct>(*this, x.derived());
  }
  // dst += alpha A x
  template <class Dest, class Rhs>
  void add_product(Dest& dst, const Rhs& x, double alpha) const {
    const int* outer = A_->outerIndexPtr();
    const int* inner = A_->innerIndexPtr();
    const double* val = A_->valuePtr();
    tbb::parallel_for(tbb::blocked_range<Eigen::Index>(0, A_->rows(), 512), [&](const auto& r) {
      for (Eigen::Index i = r.begin(); i != r.end(); ++i) {
        double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
        int q = outer[i];
        const int end = outer[i + 1];
        for (; q + 4 <= end; q += 4) {
          s0 += val[q] * x.coeff(inner[q]);
          s1 += val[q + 1] * x.coeff(inner[q + 1]);
          s2 += val[q + 2] * x.coeff(inner[q + 2]);
          s3 += val[q + 3] * x.coeff(inner[q + 3]);
        }
        if (q < end) s0 += val[q] * x.coeff(inner[q]);
        if (q + 1 < end) s1 += val[q + 1] * x.coeff(inner[q + 1]);
        if (q + 2 < end) s2 += val[q + 2] * x.coeff(inner[q + 2]);
        dst.coeffRef(i) += alpha * ((s0 + s1) + (s2 + s3));
      }
    });
  }

private:
  const SparseMatrix* A_;
};

}  // namespace mpsfx::mps

namespace Eigen::internal {
template <class Rhs>
struct generic_product_impl<mpsfx::mps::ParallelSpmv, Rhs, SparseShape, DenseShape, GemvProduct>
    : generic_product_impl_base<mpsfx::mps::ParallelSpmv, Rhs, generic_product_impl<mpsfx::mps::ParallelSpmv, Rhs>> {
  template <class Dest>
  static void scaleAndAddTo(Dest& dst, const mpsfx::mps::ParallelSpmv& lhs, const Rhs& rhs, const double& alpha) {
    lhs.add_product(dst, rhs, alpha);
  }
};
}  // namespace Eigen::internal

namespace mpsfx::mps {
namespace {

// Eigen's preconditioners read the matrix itself; these take it out of the product wrapper. Jacobi has its own
// class: Eigen's DiagonalPreconditioner behind MatrixPreconditioner gives the same iterates but made the 8k solve
// 5.3 ms instead of 4.1 ms (BM_PpeSolve/cg_jacobi_8k, 23 iterations, 2026-12-17).
// D^-1 of A's diagonal, 1 where a diagonal entry is 0.
Eigen::VectorXd inverse_diagonal(const SparseMatrix& A) {
  const Eigen::VectorXd d = A.diagonal();
  return (d.array() != 0.0).select(d.cwiseInverse(), 1.0);
}

class JacobiPreconditioner {
public:
  using StorageIndex = int;
  enum { ColsAtCompileTime = Eigen::Dynamic, MaxColsAtCompileTime = Eigen::Dynamic };
  JacobiPreconditioner() = default;
  template <class M> explicit JacobiPreconditioner(const M& m) { compute(m); }
  JacobiPreconditioner& analyzePattern(const ParallelSpmv&) { return *this; }
  JacobiPreconditioner& factorize(const ParallelSpmv& m) { return compute(m); }
  JacobiPreconditioner& compute(const ParallelSpmv& m) {
    inv_ = inverse_diagonal(m.matrix());
    return *this;
  }
  template <class Rhs> Eigen::VectorXd solve(const Rhs& b) const { return inv_.cwiseProduct(b); }
  Eigen::ComputationInfo info() const { return Eigen::Success; }
  Eigen::Index rows() const { return inv_.size(); }
  Eigen::Index cols() const { return inv_.size(); }

private:
  Eigen::VectorXd inv_;
};

template <class Inner>
class MatrixPreconditioner {
public:
  using StorageIndex = int;
  enum { ColsAtCompileTime = Eigen::Dynamic, MaxColsAtCompileTime = Eigen::Dynamic };
  MatrixPreconditioner() = default;
  MatrixPreconditioner& analyzePattern(const ParallelSpmv&) { return *this; }
  MatrixPreconditioner& factorize(const ParallelSpmv& m) { return compute(m); }
  MatrixPreconditioner& compute(const ParallelSpmv& m) {
    inner_.compute(m.matrix());
    return *this;
  }
  template <class Rhs> Eigen::VectorXd solve(const Rhs& b) const { return inner_.solve(b); }
  Eigen::ComputationInfo info() const { return inner_.info(); }
  Eigen::Index rows() const { return inner_.rows(); }
  Eigen::Index cols() const { return inner_.cols(); }

private:
  Inner inner_;
};

// Eigen's CG over the full symmetric matrix (its product row-parallel) with the preconditioner P.
template <class Preconditioner>
class EigenCg final : public LinearSolver {
public:
  EigenCg(std::string name, double tol, int maxit) : name_(std::move(name)) {
    cg_.setTolerance(tol);
    cg_.setMaxIterations(maxit);
  }
  SolveStats solve(const SparseMatrix& A, const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    SolveStats s;
    if (A.rows() == 0) return s;
    auto t0 = Clock::now();
    const ParallelSpmv op(A);
    cg_.compute(op);
    s.factor_seconds = seconds_since(t0);
    if (cg_.info() != Eigen::Success) {
      s.converged = false;
      s.residual = relative_residual(A, b, x);
      return s;
    }
    t0 = Clock::now();
    x = cg_.solveWithGuess(b, x);
    s.solve_seconds = seconds_since(t0);
    s.iterations = static_cast<int>(cg_.iterations());
    s.residual = cg_.error();
    s.converged = cg_.info() == Eigen::Success && x.allFinite();
    return s;
  }
  std::string name() const override { return name_; }
  void set_row_keys(const std::uint32_t* keys, std::size_t n) override {
    if constexpr (requires(Preconditioner& p) { p.set_row_keys(keys, n); }) cg_.preconditioner().set_row_keys(keys, n);
  }

private:
  std::string name_;
  Eigen::ConjugateGradient<ParallelSpmv, Eigen::Lower | Eigen::Upper, Preconditioner> cg_;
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
  using StorageIndex = int;
  enum { ColsAtCompileTime = Eigen::Dynamic, MaxColsAtCompileTime = Eigen::Dynamic };
  AggregationPreconditioner() = default;
  AggregationPreconditioner& analyzePattern(const ParallelSpmv&) { return *this; }
  AggregationPreconditioner& factorize(const ParallelSpmv& m) { return compute(m); }
  // Row keys (the particles' ids) of the next systems; empty: none.
  void set_row_keys(const std::uint32_t* keys, std::size_t n) { keys_.assign(keys, keys + n); }
  AggregationPreconditioner& compute(const ParallelSpmv& m) {
    const SparseMatrix& A = m.matrix();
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
      ++age_;
      return *this;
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
    return *this;
  }
  template <class Rhs> Eigen::VectorXd solve(const Rhs& b) const {
    rc_.setZero(nc_);
    const int* agg = agg_.data();
    for (Eigen::Index i = 0; i < b.size(); ++i)
      if (agg[i] >= 0) rc_[agg[i]] += b.coeff(i);
    ec_ = coarse_.solve(rc_);
    Eigen::VectorXd z(b.size());
    for (Eigen::Index i = 0; i < b.size(); ++i) z[i] = inv_[i] * b.coeff(i) + (agg[i] >= 0 ? ec_[agg[i]] : 0.0);
    return z;
  }
  Eigen::ComputationInfo info() const { return ok_ ? Eigen::Success : Eigen::NumericalIssue; }
  Eigen::Index rows() const { return inv_.size(); }
  Eigen::Index cols() const { return inv_.size(); }
  Eigen::Index coarse_size() const { return nc_; }

private:
  // Every row without an aggregate (agg < 0) joins the aggregate of its strongest neighbour that had one before
  // this pass (so joins do not chain); rows with no such neighbour stay at -1.
  static void join_strongest_neighbour(const SparseMatrix& A, std::vector<int>& agg) {
    const int n = static_cast<int>(A.rows());
    const int* outer = A.outerIndexPtr();
    const int* inner = A.innerIndexPtr();
    const double* val = A.valuePtr();
    const std::vector<int> before(agg);
    for (int i = 0; i < n; ++i) {
      if (before[i] >= 0) continue;
      double best = 0.0;
      for (int q = outer[i]; q < outer[i + 1]; ++q) {
        const int j = inner[q];
        if (j != i && before[j] >= 0 && std::abs(val[q]) > best) { best = std::abs(val[q]); agg[i] = before[j]; }
      }
    }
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
    const int n = static_cast<int>(A.rows());
    const int* outer = A.outerIndexPtr();
    const int* inner = A.innerIndexPtr();
    const double* val = A.valuePtr();
    std::vector<int> start(nc + 1, 0), members(n);
    for (int i = 0; i < n; ++i) ++start[agg[i] + 1];
    for (int c = 0; c < nc; ++c) start[c + 1] += start[c];
    {
      std::vector<int> fill(start.begin(), start.end() - 1);
      for (int i = 0; i < n; ++i) members[fill[agg[i]]++] = i;
    }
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

// Ordering: the particles are already sorted by cell, which is a good bandwidth-reducing order, so the
// incomplete factorisation keeps it (NaturalOrdering) instead of paying for AMD every step.
using IcPreconditioner =
    MatrixPreconditioner<Eigen::IncompleteCholesky<double, Eigen::Lower, Eigen::NaturalOrdering<int>>>;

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
  if (name == "iccg") return std::make_unique<EigenCg<IcPreconditioner>>(name, tol, maxit);
  if (name == "cg_jacobi") return std::make_unique<EigenCg<JacobiPreconditioner>>(name, tol, maxit);
  if (name == "cg_aggregation") return std::make_unique<EigenCg<AggregationPreconditioner>>(name, tol, maxit);
  if (name == "cholmod") return std::make_unique<Cholmod>();
  throw std::invalid_argument("unknown linear solver: " + name);
}

}  // namespace mpsfx::mps
