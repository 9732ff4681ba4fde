#pragma once
// Uniform-grid neighbour search. Cells have the size of the largest influence radius, so a particle's
// neighbours lie in the 3^D cells around its own. Built by a counting sort, which is stable: particles inside a
// cell keep ascending index order, so neighbour lists come out in the same order for any thread count.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

namespace mpsfx::mps {

// Compressed rows: the neighbours of particle i are index[offset[i] .. offset[i+1]).
struct NeighborList {
  std::vector<std::uint32_t> offset;
  std::vector<std::uint32_t> index;
  std::uint32_t begin(std::size_t i) const { return offset[i]; }
  std::uint32_t end(std::size_t i) const { return offset[i + 1]; }
  std::size_t count(std::size_t i) const { return offset[i + 1] - offset[i]; }
  std::size_t bytes() const { return (offset.capacity() + index.capacity()) * sizeof(std::uint32_t); }
};

template <int D>
class NeighborGrid {
public:
  using Vec = Eigen::Matrix<double, D, 1>;

  // include[i] == 0 leaves particle i out of the grid (it is then nobody's neighbour).
  void build(const std::vector<Vec>& x, double cell_size, const std::vector<char>* include = nullptr);

  // Permutation that orders the gridded particles by cell (for memory locality); excluded ones are dropped.
  std::vector<std::uint32_t> cell_order() const {
    return {sorted_.begin(), sorted_.begin() + static_cast<std::ptrdiff_t>(gridded_)};
  }
  // The same, without a copy. find_neighbors writes each list in this order (its runs of cells ascend, and each
  // run is a contiguous range of it), so numbering particles by it numbers every list's entries ascending.
  std::span<const std::uint32_t> cell_order_view() const { return {sorted_.data(), gridded_}; }

  // Neighbours within `radius` (<= cell size) of every particle with need[i] != 0 (empty rows elsewhere).
  // x must be the positions the grid was built from: candidates are read from the grid's cell-ordered copy.
  // Candidates are tested eight at a time where the CPU has AVX2 (sim/mps/simd.h), else by a portable loop: the
  // same lists in the same order.
  void find_neighbors(const std::vector<Vec>& x, const std::vector<char>& need, double radius,
                      NeighborList& out) const;

  // near[i] = 1 if particle i lies in a cell adjacent to (or in) a cell holding a particle with flag != 0.
  // Conservative: everything within one cell size of a flagged particle is marked.
  std::vector<char> mark_near(const std::vector<Vec>& x, const std::vector<char>& flag) const;

  double cell_size() const { return h_; }
  std::size_t cell_count() const { return cell_start_.empty() ? 0 : cell_start_.size() - 1; }
  std::size_t bytes() const;

private:
  Eigen::Matrix<int, D, 1> cell_of(const Vec& p) const;
  std::int64_t key(const Eigen::Matrix<int, D, 1>& c) const;
  template <class F>
  void for_each_neighbor_cell(const Eigen::Matrix<int, D, 1>& c, F&& f) const;
  template <class F>
  void for_each_neighbor_run(const Eigen::Matrix<int, D, 1>& c, F&& f) const;  // f(first cell, last cell)

  double h_ = 0.0;
  Vec origin_;
  Eigen::Matrix<int, D, 1> dims_;
  std::vector<std::uint32_t> cell_start_;  // size cells + 1
  static constexpr std::size_t kPad = 8;  // the search's widest group
  std::vector<std::uint32_t> sorted_;      // particle indices ordered by cell (gridded_ of them, then kPad of padding)
  std::size_t gridded_ = 0;
  // Their positions relative to origin_, in the same order, one float array per axis: the search tests every
  // candidate in float, several at a time, and only candidates within rounding of the radius in double
  // (find_neighbors), so the lists are exactly those of a double-precision test.
  std::array<std::vector<float>, D> xf_;
  double extent_ = 0.0;  // largest |x - origin_| of a gridded particle (bounds the float rounding)
  // find_neighbors' per-block output buffers, kept between calls (one search at a time per grid).
  mutable std::vector<std::vector<std::uint32_t>> buf_;
};

// Reference: O(N^2) search, for tests.
template <int D>
void brute_force_neighbors(const std::vector<Eigen::Matrix<double, D, 1>>& x, const std::vector<char>& need,
                           double radius, NeighborList& out);

}  // namespace mpsfx::mps
