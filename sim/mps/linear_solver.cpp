#include "sim/mps/linear_solver.h"

#include <dlfcn.h>

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <vector>

#include <Eigen/CholmodSupport>
#include <Eigen/IterativeLinearSolvers>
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
// triangles stored, so its compressed columns are also its rows; each row is summed in stored order by one thread,
// so the product does not depend on the thread count.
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
        double s = 0.0;
        for (int q = outer[i]; q < outer[i + 1]; ++q) s += val[q] * x.coeff(inner[q]);
        dst.coeffRef(i) += alpha * s;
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
class JacobiPreconditioner {
public:
  using StorageIndex = int;
  enum { ColsAtCompileTime = Eigen::Dynamic, MaxColsAtCompileTime = Eigen::Dynamic };
  JacobiPreconditioner() = default;
  template <class M> explicit JacobiPreconditioner(const M& m) { compute(m); }
  JacobiPreconditioner& analyzePattern(const ParallelSpmv&) { return *this; }
  JacobiPreconditioner& factorize(const ParallelSpmv& m) { return compute(m); }
  JacobiPreconditioner& compute(const ParallelSpmv& m) {
    const Eigen::VectorXd d = m.matrix().diagonal();
    inv_ = (d.array() != 0.0).select(d.cwiseInverse(), 1.0);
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

private:
  std::string name_;
  Eigen::ConjugateGradient<ParallelSpmv, Eigen::Lower | Eigen::Upper, Preconditioner> cg_;
};

// Ordering: the particles are already sorted by cell, which is a good bandwidth-reducing order, so the
// incomplete factorisation keeps it (NaturalOrdering) instead of paying for AMD every step.
using IcPreconditioner =
    MatrixPreconditioner<Eigen::IncompleteCholesky<double, Eigen::Lower, Eigen::NaturalOrdering<int>>>;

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

class Cholmod final : public LinearSolver {
public:
  Cholmod() { serialise_openmp(); }
  SolveStats solve(const SparseMatrix& A, const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    SolveStats s;
    if (A.rows() == 0) return s;
    auto t0 = Clock::now();
    // The sparsity pattern changes every step (particles move), so the analysis (fill-reducing ordering and
    // symbolic factorisation) is redone when it differs from the last one analysed; a second matrix of the same
    // pattern in one step (the projection's density correction) is only factorised.
    if (!same_pattern(A)) {
      llt_.analyzePattern(A);
      outer_.assign(A.outerIndexPtr(), A.outerIndexPtr() + A.outerSize() + 1);
      inner_.assign(A.innerIndexPtr(), A.innerIndexPtr() + A.nonZeros());
    }
    llt_.factorize(A);
    s.factor_seconds = seconds_since(t0);
    if (llt_.info() != Eigen::Success) {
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
  bool same_pattern(const SparseMatrix& A) const {
    return A.isCompressed() && outer_.size() == std::size_t(A.outerSize() + 1) &&
           inner_.size() == std::size_t(A.nonZeros()) &&
           std::equal(outer_.begin(), outer_.end(), A.outerIndexPtr()) &&
           std::equal(inner_.begin(), inner_.end(), A.innerIndexPtr());
  }
  Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> llt_;
  std::vector<int> outer_, inner_;  // the pattern llt_ was analysed for
};

}  // namespace

std::unique_ptr<LinearSolver> make_linear_solver(const std::string& name, double tol, int maxit) {
  if (name == "iccg") return std::make_unique<EigenCg<IcPreconditioner>>(name, tol, maxit);
  if (name == "cg_jacobi") return std::make_unique<EigenCg<JacobiPreconditioner>>(name, tol, maxit);
  if (name == "cholmod") return std::make_unique<Cholmod>();
  throw std::invalid_argument("unknown linear solver: " + name);
}

}  // namespace mpsfx::mps
