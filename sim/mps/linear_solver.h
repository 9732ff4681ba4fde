#pragma once
// Linear solvers for the pressure Poisson equation A p = b (A symmetric positive definite, both triangles stored).
#include <cstdint>
#include <cstddef>
#include <memory>
#include <string>

#include <Eigen/Sparse>

namespace mpsfx::mps {

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

struct SolveStats {
  int iterations = 0;
  double residual = 0.0;  // relative residual |Ap - b| / |b|
  bool converged = true;
  double factor_seconds = 0.0;  // preconditioner or factorisation
  double solve_seconds = 0.0;
};

class LinearSolver {
public:
  virtual ~LinearSolver() = default;
  // x holds the initial guess on entry (iterative solvers are warm-started) and the solution on exit.
  virtual SolveStats solve(const SparseMatrix& A, const Eigen::VectorXd& b, Eigen::VectorXd& x) = 0;
  virtual std::string name() const = 0;
  // A direct solver keeps no state between solves that another right-hand side or matrix could spoil (iterative
  // ones keep their warm start in x, which the caller owns), so one instance may serve several systems.
  virtual bool direct() const { return false; }
  // A stable key for each row of the next systems (the particle ids of a PPE's unknowns), for solvers that reuse
  // work from earlier systems whose rows were the same particles (cg_aggregation's coarse level). Optional.
  virtual void set_row_keys(const std::uint32_t* keys, std::size_t n) {}
};

// "iccg": CG + Eigen IncompleteCholesky; "cg_jacobi": CG + diagonal; "cg_aggregation": CG + a two-level
// preconditioner (diagonal + a coarse solve on plain aggregates); "cholmod": CHOLMOD supernodal LLT.
std::unique_ptr<LinearSolver> make_linear_solver(const std::string& name, double tolerance, int max_iterations);

}  // namespace mpsfx::mps
