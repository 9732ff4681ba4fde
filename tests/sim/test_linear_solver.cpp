// The PPE's linear solvers on a system of the PPE's form: a cube of particles on a lattice, the MPS Laplacian's
// weights w = re/r - 1 (re = 2.1 l0) between them; above the top face a free surface (Dirichlet p = 0: those
// neighbours enter the diagonal only), the other faces closed (no neighbours beyond them, like a tank of
// pressure-carrying wall particles), and the small compressibility term on the diagonal.
#include <cmath>
#include <cstdint>
#include <vector>

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include "sim/mps/linear_solver.h"

namespace mpsfx::mps {
namespace {

struct System {
  SparseMatrix A;
  Eigen::VectorXd b;
};

// m^3 unknowns (k is the vertical). The right-hand side is A x for a smooth x (a hydrostatic-like field with a
// lateral wave), so the error that Jacobi is slow to remove is present.
System lattice_system(int m) {
  const double re = 2.1;
  const int reach = 2;
  auto index = [m](int i, int j, int k) { return (k * m + j) * m + i; };
  std::vector<Eigen::Triplet<double>> t;
  for (int k = 0; k < m; ++k)
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < m; ++i) {
        double diag = 1e-6;
        for (int dk = -reach; dk <= reach; ++dk)
          for (int dj = -reach; dj <= reach; ++dj)
            for (int di = -reach; di <= reach; ++di) {
              const double r = std::sqrt(double(di * di + dj * dj + dk * dk));
              if (r == 0.0 || r >= re) continue;
              const double w = re / r - 1.0;
              const int a = i + di, b = j + dj, c = k + dk;
              if (a < 0 || a >= m || b < 0 || b >= m || c < 0) continue;  // closed faces
              diag += w;
              if (c < m) t.emplace_back(index(i, j, k), index(a, b, c), -w);  // c >= m: the free surface
            }
        t.emplace_back(index(i, j, k), index(i, j, k), diag);
      }
  System s;
  const int n = m * m * m;
  s.A.resize(n, n);
  s.A.setFromTriplets(t.begin(), t.end());
  s.A.makeCompressed();
  Eigen::VectorXd x(n);
  const double pi = std::acos(-1.0);
  for (int k = 0; k < m; ++k)
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < m; ++i)
        x[index(i, j, k)] = (m - k) * (1.0 + 0.2 * std::cos(pi * i / m) * std::cos(2.0 * pi * j / m));
  s.b = s.A * x;
  return s;
}

struct Solved {
  Eigen::VectorXd x;
  SolveStats stats;
};

Solved solve(const std::string& name, const System& s, double tol) {
  auto solver = make_linear_solver(name, tol, 5000);
  Solved r;
  r.x = Eigen::VectorXd::Zero(s.b.size());
  r.stats = solver->solve(s.A, s.b, r.x);
  return r;
}

TEST(LinearSolver, IterativeSolversAgreeWithCholmod) {
  const System s = lattice_system(20);
  const Solved direct = solve("cholmod", s, 0.0);
  ASSERT_TRUE(direct.stats.converged);
  EXPECT_LT(direct.stats.residual, 1e-12);
  for (const char* name : {"iccg", "cg_jacobi", "cg_aggregation"}) {
    const Solved r = solve(name, s, 1e-10);
    ASSERT_TRUE(r.stats.converged) << name;
    EXPECT_LE(r.stats.residual, 1e-10) << name;
    EXPECT_LT((r.x - direct.x).norm() / direct.x.norm(), 1e-7) << name;
  }
}

// The coarse correction is what stops the iteration count growing with the system's size: Jacobi's count roughly
// doubles from 16^3 to 32^3 unknowns (the smooth error needs ~ m iterations), the two-level one stays within a
// few iterations. Measured 2026-12-17: cg_jacobi 72 / 142, cg_aggregation 35 / 38 at 1e-8.
TEST(LinearSolver, AggregationKeepsTheIterationCountAsTheSystemGrows) {
  const System small = lattice_system(16), large = lattice_system(32);
  const Solved js = solve("cg_jacobi", small, 1e-8), jl = solve("cg_jacobi", large, 1e-8);
  const Solved as = solve("cg_aggregation", small, 1e-8), al = solve("cg_aggregation", large, 1e-8);
  for (const Solved* r : {&js, &jl, &as, &al}) ASSERT_TRUE(r->stats.converged);
  EXPECT_GT(jl.stats.iterations, 1.6 * js.stats.iterations) << js.stats.iterations << " -> " << jl.stats.iterations;
  EXPECT_LT(al.stats.iterations, 1.3 * as.stats.iterations) << as.stats.iterations << " -> " << al.stats.iterations;
  EXPECT_LT(2 * al.stats.iterations, jl.stats.iterations);
}

TEST(LinearSolver, AggregationIsBitIdenticalForOneAndTwoThreads) {
  const System s = lattice_system(24);
  Solved one, two;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = solve("cg_aggregation", s, 1e-6);
  }
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
    two = solve("cg_aggregation", s, 1e-6);
  }
  ASSERT_EQ(one.stats.iterations, two.stats.iterations);
  for (Eigen::Index i = 0; i < s.b.size(); ++i) ASSERT_EQ(one.x[i], two.x[i]) << i;
}

// The CG's dot products are summed in fixed blocks of rows joined in order: every iterate is the same on any thread
// count, whatever the preconditioner.
TEST(LinearSolver, CgIsBitIdenticalForOneAndTwoThreads) {
  const System s = lattice_system(24);
  for (const char* name : {"cg_jacobi", "iccg"}) {
    Solved one, two;
    {
      tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
      one = solve(name, s, 1e-6);
    }
    {
      tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 2);
      two = solve(name, s, 1e-6);
    }
    ASSERT_GT(one.stats.iterations, 10) << name;
    ASSERT_EQ(one.stats.iterations, two.stats.iterations) << name;
    for (Eigen::Index i = 0; i < s.b.size(); ++i) ASSERT_EQ(one.x[i], two.x[i]) << name << " " << i;
  }
}

// Keyed systems (a PPE every step, its rows the particles' ids) reuse the coarse level between rebuilds, finding
// the aggregates through the keys: the same system with its rows shuffled converges as fast as the original, and
// rows whose key the coarse level has never seen (particles new to the system) join a neighbour's aggregate.
TEST(LinearSolver, AggregationReusesItsCoarseLevelThroughTheRowKeys) {
  const System s = lattice_system(20);
  const int n = static_cast<int>(s.A.rows());
  auto solver = make_linear_solver("cg_aggregation", 1e-8, 5000);
  std::vector<std::uint32_t> keys(n);
  for (int i = 0; i < n; ++i) keys[i] = static_cast<std::uint32_t>(i);
  solver->set_row_keys(keys.data(), keys.size());
  Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
  const SolveStats first = solver->solve(s.A, s.b, x);
  ASSERT_TRUE(first.converged);
  // Row r of the shuffled system is row perm[r] of the original.
  Eigen::VectorXi perm(n);
  for (int r = 0; r < n; ++r) perm[r] = static_cast<int>((std::int64_t(r) * 7919) % n);  // 7919 is prime, n = 8000
  Eigen::PermutationMatrix<Eigen::Dynamic, Eigen::Dynamic, int> P(perm);
  const SparseMatrix B = SparseMatrix(P.transpose() * s.A * P);
  const Eigen::VectorXd c = P.transpose() * s.b;
  for (int r = 0; r < n; ++r) keys[r] = static_cast<std::uint32_t>(perm[r]);
  solver->set_row_keys(keys.data(), keys.size());
  Eigen::VectorXd y = Eigen::VectorXd::Zero(n);
  const SolveStats reused = solver->solve(B, c, y);
  ASSERT_TRUE(reused.converged);
  EXPECT_LE(reused.residual, 1e-8);
  EXPECT_LE(std::abs(reused.iterations - first.iterations), 1) << first.iterations << " vs " << reused.iterations;
  EXPECT_LT((P * y - x).norm() / x.norm(), 1e-6);
  // Half the rows under keys the coarse level has not seen: still far better than Jacobi.
  for (int r = 0; r < n; r += 2) keys[r] = static_cast<std::uint32_t>(n + r);
  solver->set_row_keys(keys.data(), keys.size());
  y.setZero();
  const SolveStats partial = solver->solve(B, c, y);
  ASSERT_TRUE(partial.converged);
  EXPECT_LE(partial.residual, 1e-8);
  const SolveStats jacobi = solve("cg_jacobi", System{B, c}, 1e-8).stats;
  EXPECT_LT(2 * partial.iterations, jacobi.iterations) << partial.iterations << " vs Jacobi " << jacobi.iterations;
}

// Rows with no off-diagonal entry (a particle pinned alone) make aggregates of one; the coarse matrix stays SPD.
TEST(LinearSolver, AggregationHandlesIsolatedRows) {
  System s = lattice_system(10);
  const int n = static_cast<int>(s.A.rows());
  SparseMatrix B(n + 3, n + 3);
  std::vector<Eigen::Triplet<double>> t;
  for (int c = 0; c < s.A.outerSize(); ++c)
    for (SparseMatrix::InnerIterator it(s.A, c); it; ++it) t.emplace_back(it.row(), it.col(), it.value());
  for (int k = 0; k < 3; ++k) t.emplace_back(n + k, n + k, 2.0 + k);
  B.setFromTriplets(t.begin(), t.end());
  B.makeCompressed();
  System e{B, Eigen::VectorXd::Ones(n + 3)};
  e.b.head(n) = s.b;
  const Solved r = solve("cg_aggregation", e, 1e-10);
  ASSERT_TRUE(r.stats.converged);
  EXPECT_NEAR(r.x[n + 2], 1.0 / 4.0, 1e-9);
  EXPECT_LE(r.stats.residual, 1e-10);
}

}  // namespace
}  // namespace mpsfx::mps
