#pragma once
// Neighbour-search checks against the O(N^2) brute force, shared by tests_sim (the search as built) and
// tests_neighbor_scalar (the same source compiled without its SIMD path).
#include <algorithm>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "sim/mps/neighbor_grid.h"

namespace mpsfx::test {

template <int D>
using Pts = std::vector<Eigen::Matrix<double, D, 1>>;

template <int D>
Pts<D> random_points(std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  Pts<D> x(D == 2 ? 3000 : 4000);
  for (auto& p : x)
    for (int k = 0; k < D; ++k) p[k] = U(rng) * (k == 0 ? 2.0 : 1.0);
  return x;
}

// The grid's lists for radius r equal the brute force's (as sets per particle); returns the number of pairs.
template <int D>
std::size_t expect_lists_equal_brute_force(const Pts<D>& x, const std::vector<char>& need, double r) {
  mps::NeighborGrid<D> grid;
  grid.build(x, r);
  mps::NeighborList a, b;
  grid.find_neighbors(x, need, r, a);
  mps::brute_force_neighbors<D>(x, need, r, b);
  EXPECT_EQ(a.offset, b.offset);
  std::size_t pairs = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    std::vector<std::uint32_t> sa(a.index.begin() + a.begin(i), a.index.begin() + a.end(i));
    std::vector<std::uint32_t> sb(b.index.begin() + b.begin(i), b.index.begin() + b.end(i));
    std::sort(sa.begin(), sa.end());
    EXPECT_EQ(sa, sb) << "particle " << i;
    if (sa != sb) break;
    pairs += sa.size();
  }
  return pairs;
}

// Random points, every third particle without a list.
template <int D>
void check_neighbors(std::uint32_t seed) {
  const Pts<D> x = random_points<D>(seed);
  std::vector<char> need(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) need[i] = (i % 3) != 0;
  EXPECT_GT(expect_lists_equal_brute_force<D>(x, need, 0.07), x.size());  // the test is not vacuous
}

// The search tests candidates in float and decides those within float rounding of the radius in double: pairs a
// relative 1e-12 .. 1e-5 inside and outside the radius, far from the origin (where float rounding is coarsest),
// must come out exactly as the double-precision brute force says.
inline void check_pairs_at_the_radius() {
  const double r = 0.0525;
  Pts<3> x;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (const double rel : {1e-12, 1e-9, 1e-7, 1e-6, 1e-5})
    for (const double sign : {-1.0, 1.0})
      for (int k = 0; k < 40; ++k) {
        const Eigen::Vector3d a(3.0 + 0.5 * U(rng), 5.0 + 0.5 * U(rng), 1.0 + 0.5 * U(rng));
        const Eigen::Vector3d dir = Eigen::Vector3d(U(rng), U(rng), U(rng)).normalized();
        x.push_back(a);
        x.push_back(a + r * (1.0 + sign * rel) * dir);
      }
  std::vector<char> need(x.size(), 1);
  const std::size_t inside = expect_lists_equal_brute_force<3>(x, need, r);
  EXPECT_GT(inside, x.size() / 4);  // the pairs a hair inside the radius are there (and random others)
}

}  // namespace mpsfx::test
