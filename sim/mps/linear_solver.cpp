#include "sim/mps/linear_solver.h"

#include <chrono>
#include <stdexcept>

#include <Eigen/CholmodSupport>
#include <Eigen/IterativeLinearSolvers>

namespace mpsfx::mps {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

double relative_residual(const SparseMatrix& A, const Eigen::VectorXd& b, const Eigen::VectorXd& x) {
  const double nb = b.norm();
  return nb > 0 ? (A * x - b).norm() / nb : (A * x).norm();
}

// Eigen's CG over the full symmetric matrix with the preconditioner P.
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
    cg_.compute(A);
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
  Eigen::ConjugateGradient<SparseMatrix, Eigen::Lower | Eigen::Upper, Preconditioner> cg_;
};

// Ordering: the particles are already sorted by cell, which is a good bandwidth-reducing order, so the
// incomplete factorisation keeps it (NaturalOrdering) instead of paying for AMD every step.
using IcPreconditioner = Eigen::IncompleteCholesky<double, Eigen::Lower, Eigen::NaturalOrdering<int>>;

class Cholmod final : public LinearSolver {
public:
  SolveStats solve(const SparseMatrix& A, const Eigen::VectorXd& b, Eigen::VectorXd& x) override {
    SolveStats s;
    if (A.rows() == 0) return s;
    auto t0 = Clock::now();
    // The sparsity pattern changes every step (particles move), so analysis and factorisation are redone.
    llt_.compute(A);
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

private:
  Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> llt_;
};

}  // namespace

std::unique_ptr<LinearSolver> make_linear_solver(const std::string& name, double tol, int maxit) {
  if (name == "iccg") return std::make_unique<EigenCg<IcPreconditioner>>(name, tol, maxit);
  if (name == "cg_jacobi") return std::make_unique<EigenCg<Eigen::DiagonalPreconditioner<double>>>(name, tol, maxit);
  if (name == "cholmod") return std::make_unique<Cholmod>();
  throw std::invalid_argument("unknown linear solver: " + name);
}

}  // namespace mpsfx::mps
