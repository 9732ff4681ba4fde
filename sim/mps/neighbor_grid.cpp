#include "sim/mps/neighbor_grid.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <tbb/parallel_for.h>
// Where the CPU has AVX2 (chosen at run time; the build itself targets baseline x86-64) candidates are tested eight
// at a time; elsewhere by the portable loop. MPSFX_SCALAR_NEIGHBOR_SEARCH builds the portable loop only
// (tests_neighbor_scalar).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(MPSFX_SCALAR_NEIGHBOR_SEARCH)
#define MPSFX_NEIGHBOR_AVX2 1
#include <immintrin.h>

#include "sim/mps/simd.h"
#endif

namespace mpsfx::mps {

#if defined(MPSFX_NEIGHBOR_AVX2)
namespace {

bool use_avx2() { return avx2_kernels_active(); }

// kCompress[m]: the lanes set in the 8-bit mask m, in ascending order, then zeros: a permutation that moves a
// group's kept candidates to its front.
struct CompressTable {
  alignas(32) std::int32_t lane[256][8];
};
constexpr CompressTable make_compress_table() {
  CompressTable t{};
  for (int m = 0; m < 256; ++m) {
    int k = 0;
    for (int b = 0; b < 8; ++b)
      if ((m >> b) & 1) t.lane[m][k++] = b;
  }
  return t;
}
constexpr CompressTable kCompress = make_compress_table();

// The candidates s0 .. e-1 of one run, eight at a time: the same float test and double test of the shell between
// in2 and out2 as the portable loop in find_neighbors, so the same lists in the same order; the kept candidates
// are packed by one permutation and stored eight wide (up to seven entries past the kept ones are scratch). The
// survivors are packed without a branch: a loop over the set bits runs 0-8 times at random once the fluid is
// disordered, and its mispredictions made the search 2.7x slower after the dam break's first 0.1 s.
template <int D>
__attribute__((target("avx2,popcnt"))) std::uint32_t* scan_run_avx2(
    const float* px, const float* py, const float* pz, const std::uint32_t* sorted, std::uint32_t s0, std::uint32_t e,
    const float* xif, float in2, float out2, const Eigen::Matrix<double, D, 1>* x, const Eigen::Matrix<double, D, 1>& xi,
    double r2, std::uint32_t self, std::uint32_t* out) {
  const __m256 vin = _mm256_set1_ps(in2), vout = _mm256_set1_ps(out2);
  const __m256 cx = _mm256_set1_ps(xif[0]), cy = _mm256_set1_ps(xif[1]), cz = _mm256_set1_ps(xif[D - 1]);
  const __m256i vself = _mm256_set1_epi32(static_cast<int>(self));
  for (std::uint32_t q = s0; q < e; q += 8) {
    const __m256 dx = _mm256_sub_ps(_mm256_loadu_ps(px + q), cx), dy = _mm256_sub_ps(_mm256_loadu_ps(py + q), cy);
    __m256 d2 = _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy));
    if constexpr (D == 3) {
      const __m256 dz = _mm256_sub_ps(_mm256_loadu_ps(pz + q), cz);
      d2 = _mm256_add_ps(d2, _mm256_mul_ps(dz, dz));
    }
    const unsigned live = e - q >= 8 ? 0xFFu : (1u << (e - q)) - 1u;
    unsigned in = static_cast<unsigned>(_mm256_movemask_ps(_mm256_cmp_ps(d2, vin, _CMP_LT_OQ))) & live;
    unsigned border = static_cast<unsigned>(_mm256_movemask_ps(_mm256_cmp_ps(d2, vout, _CMP_LT_OQ))) & live & ~in;
    while (border) [[unlikely]] {
      const int b = __builtin_ctz(border);
      if ((x[sorted[q + b]] - xi).squaredNorm() < r2) in |= 1u << b;
      border &= border - 1;
    }
    const __m256i idx = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(sorted + q));
    in &= ~static_cast<unsigned>(_mm256_movemask_ps(_mm256_castsi256_ps(_mm256_cmpeq_epi32(idx, vself))));
    const __m256i perm = _mm256_load_si256(reinterpret_cast<const __m256i*>(kCompress.lane[in]));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(out), _mm256_permutevar8x32_epi32(idx, perm));
    out += __builtin_popcount(in);
  }
  return out;
}

}  // namespace

#endif

template <int D>
Eigen::Matrix<int, D, 1> NeighborGrid<D>::cell_of(const Vec& p) const {
  Eigen::Matrix<int, D, 1> c;
  for (int k = 0; k < D; ++k) {
    const int ck = static_cast<int>(std::floor((p[k] - origin_[k]) / h_));
    c[k] = std::min(std::max(ck, 0), dims_[k] - 1);
  }
  return c;
}

template <int D>
std::int64_t NeighborGrid<D>::key(const Eigen::Matrix<int, D, 1>& c) const {
  std::int64_t k = c[D - 1];
  for (int d = D - 2; d >= 0; --d) k = k * dims_[d] + c[d];
  return k;
}

template <int D>
template <class F>
void NeighborGrid<D>::for_each_neighbor_cell(const Eigen::Matrix<int, D, 1>& c, F&& f) const {
  for_each_neighbor_run(c, [&](std::int64_t first, std::int64_t last) {
    for (std::int64_t k = first; k <= last; ++k) f(k);
  });
}

template <int D>
template <class F>
void NeighborGrid<D>::for_each_neighbor_run(const Eigen::Matrix<int, D, 1>& c, F&& f) const {
  // Cells adjacent along x have consecutive keys, so the 3^D neighbourhood is 3^(D-1) runs of consecutive
  // cells, each one contiguous range of sorted_. Fixed order (last axis slowest): results do not depend on threads.
  Eigen::Matrix<int, D, 1> lo, hi;
  for (int k = 0; k < D; ++k) {
    lo[k] = std::max(c[k] - 1, 0);
    hi[k] = std::min(c[k] + 1, dims_[k] - 1);
  }
  if constexpr (D == 2) {
    for (int y = lo[1]; y <= hi[1]; ++y) f(key(Eigen::Vector2i(lo[0], y)), key(Eigen::Vector2i(hi[0], y)));
  } else {
    for (int z = lo[2]; z <= hi[2]; ++z)
      for (int y = lo[1]; y <= hi[1]; ++y) f(key(Eigen::Vector3i(lo[0], y, z)), key(Eigen::Vector3i(hi[0], y, z)));
  }
}

template <int D>
void NeighborGrid<D>::build(const std::vector<Vec>& x, double cell_size, const std::vector<char>* include) {
  if (!(cell_size > 0)) throw std::invalid_argument("NeighborGrid: cell size must be positive");
  h_ = cell_size;
  const std::size_t n = x.size();
  Vec lo = Vec::Constant(0.0), hi = Vec::Constant(0.0);
  bool any = false;
  for (std::size_t i = 0; i < n; ++i) {
    if (include && !(*include)[i]) continue;
    if (!x[i].allFinite()) continue;  // a NaN particle is reported by the solver's checks, not gridded
    if (!any) { lo = hi = x[i]; any = true; }
    lo = lo.cwiseMin(x[i]);
    hi = hi.cwiseMax(x[i]);
  }
  origin_ = lo - Vec::Constant(h_);
  std::int64_t cells = 1;
  for (int k = 0; k < D; ++k) {
    dims_[k] = static_cast<int>(std::floor((hi[k] - origin_[k]) / h_)) + 2;
    cells *= dims_[k];
  }
  if (cells > (std::int64_t(1) << 31))
    throw std::runtime_error("NeighborGrid: particles spread over too many cells (runaway particles?)");

  std::vector<std::uint32_t> keys(n, UINT32_MAX);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i)
      if ((!include || (*include)[i]) && x[i].allFinite()) keys[i] = static_cast<std::uint32_t>(key(cell_of(x[i])));
  });
  cell_start_.assign(static_cast<std::size_t>(cells) + 1, 0);
  for (std::size_t i = 0; i < n; ++i)
    if (keys[i] != UINT32_MAX) ++cell_start_[keys[i] + 1];
  for (std::size_t c = 0; c < static_cast<std::size_t>(cells); ++c) cell_start_[c + 1] += cell_start_[c];
  gridded_ = cell_start_.back();
  sorted_.assign(gridded_ + kPad, 0);  // the search reads up to eight candidates at a time and may overrun a run
  std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t i = 0; i < n; ++i)
    if (keys[i] != UINT32_MAX) sorted_[fill[keys[i]]++] = static_cast<std::uint32_t>(i);
  // Positions in cell order: a neighbour search streams through them instead of gathering x[sorted_[s]].
  for (auto& a : xf_) a.assign(gridded_ + kPad, 0.0f);  // padded as sorted_
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, gridded_, 4096), [&](const auto& r) {
    for (std::size_t s = r.begin(); s != r.end(); ++s)
      for (int k = 0; k < D; ++k) xf_[k][s] = static_cast<float>(x[sorted_[s]][k] - origin_[k]);
  });
  extent_ = any ? (hi - origin_).maxCoeff() : 0.0;
}

template <int D>
void NeighborGrid<D>::find_neighbors(const std::vector<Vec>& x, const std::vector<char>& need, double radius,
                                     NeighborList& out) const {
  const std::size_t n = x.size();
  const double r2 = radius * radius;
  // The float test's error: each coordinate relative to origin_ is rounded once (half an ulp of extent_, at most
  // 6e-8 extent_), so a float distance is within 2 sqrt(D) 6e-8 extent_ of the double one, plus the float
  // arithmetic's few ulps of the radius. Candidates inside r - margin are neighbours, outside r + margin are not;
  // the thin shell between is decided by the double test (a few candidates in 10^4).
  const double margin = 4e-7 * extent_ + 1e-6 * radius;
  const float in2 = static_cast<float>(std::max(radius - margin, 0.0) * std::max(radius - margin, 0.0));
  const float out2 = static_cast<float>((radius + margin) * (radius + margin));
  out.offset.assign(n + 1, 0);
#if defined(MPSFX_NEIGHBOR_AVX2)
  const bool avx2 = use_avx2();
#endif
  // One pass: fixed blocks of particles fill their own buffers, which are then concatenated in block order.
  // Block boundaries do not depend on the thread count, so neither does the result.
  constexpr std::size_t kBlock = 512;
  const std::size_t nblocks = (n + kBlock - 1) / kBlock;
  // The blocks' buffers persist between calls: grown from empty every call, their reallocations and zero fills cost
  // about a fifth of the search at 64k particles.
  if (buf_.size() < nblocks) buf_.resize(nblocks);
  std::vector<std::size_t> filled(nblocks, 0);
  tbb::parallel_for(std::size_t(0), nblocks, [&](std::size_t b) {
    auto& local = buf_[b];
    std::size_t used = 0;
    for (std::size_t i = b * kBlock; i < std::min(n, (b + 1) * kBlock); ++i) {
      if (!need[i] || !x[i].allFinite()) continue;
      const Vec xi = x[i];
      float xif[D];
      for (int k = 0; k < D; ++k) xif[k] = static_cast<float>(xi[k] - origin_[k]);
      const std::size_t before = used;
      for_each_neighbor_run(cell_of(xi), [&](std::int64_t first, std::int64_t last) {
        const std::uint32_t s0 = cell_start_[first], e = cell_start_[last + 1];
        // + kPad: the wide loops store a whole group, kept or not, past the last kept candidate.
        if (local.size() < used + (e - s0) + kPad) local.resize(2 * (used + (e - s0) + kPad));
        std::uint32_t* out_p = local.data() + used;
#if defined(MPSFX_NEIGHBOR_AVX2)
        if (avx2) {
          out_p = scan_run_avx2<D>(xf_[0].data(), xf_[1].data(), xf_[D - 1].data(), sorted_.data(), s0, e, xif, in2,
                                   out2, x.data(), xi, r2, static_cast<std::uint32_t>(i), out_p);
          used = static_cast<std::size_t>(out_p - local.data());
          return;
        }
#endif
        constexpr std::uint32_t kChunk = 64;
        std::int32_t verdict[kChunk];  // 2: inside, 1: within rounding of the radius, 0: outside
        for (std::uint32_t c0 = s0; c0 < e; c0 += kChunk) {
          const std::uint32_t len = std::min(kChunk, e - c0);
          // Vectorised (no branches, no stores but the verdicts): the distance of each candidate in float.
          const float* px = xf_[0].data() + c0;
          const float* py = xf_[1].data() + c0;
          const float* pz = D == 3 ? xf_[D - 1].data() + c0 : nullptr;
          for (std::uint32_t q = 0; q < len; ++q) {
            const float dx = px[q] - xif[0], dy = py[q] - xif[1];
            float d2 = dx * dx + dy * dy;
            if constexpr (D == 3) {
              const float dz = pz[q] - xif[D - 1];
              d2 += dz * dz;
            }
            verdict[q] = static_cast<std::int32_t>(d2 < in2) + static_cast<std::int32_t>(d2 < out2);
          }
          // Branch-free: every candidate is written, and kept by advancing past it when it is a neighbour (about
          // one candidate in six is: the cube of 3^D cells around a ball of radius h).
          for (std::uint32_t q = 0; q < len; ++q) {
            const std::uint32_t j = sorted_[c0 + q];
            *out_p = j;
            bool keep = verdict[q] == 2;
            if (verdict[q] == 1) [[unlikely]]
              keep = (x[j] - xi).squaredNorm() < r2;
            out_p += keep & (j != i);
          }
        }
        used = static_cast<std::size_t>(out_p - local.data());
      });
      out.offset[i + 1] = static_cast<std::uint32_t>(used - before);
    }
    filled[b] = used;
  });
  for (std::size_t i = 0; i < n; ++i) out.offset[i + 1] += out.offset[i];
  out.index.resize(out.offset[n]);
  tbb::parallel_for(std::size_t(0), nblocks, [&](std::size_t b) {
    std::copy(buf_[b].begin(), buf_[b].begin() + static_cast<std::ptrdiff_t>(filled[b]),
              out.index.begin() + out.offset[b * kBlock]);
  });
}

template <int D>
std::vector<char> NeighborGrid<D>::mark_near(const std::vector<Vec>& x, const std::vector<char>& flag) const {
  // The cells holding a flagged particle, dilated by one cell (the 3^D neighbourhood is symmetric, so a particle's
  // neighbourhood holds a flagged cell exactly when its own cell lies in the dilation); then each gridded particle
  // takes its cell's mark, walked cell by cell through sorted_ (no cell_of, no 3^D lookups per particle: a tank's
  // ~6 walls per fluid particle made that 7 % of an 8k step).
  const std::size_t nc = cell_count();
  std::vector<char> near_cell(nc, 0), near(x.size(), 0);
  for (std::size_t c = 0; c < nc; ++c) {
    bool flagged = false;
    for (std::uint32_t s = cell_start_[c]; s < cell_start_[c + 1] && !flagged; ++s) flagged = flag[sorted_[s]] != 0;
    if (!flagged) continue;
    Eigen::Matrix<int, D, 1> cc;  // the inverse of key()
    auto k = static_cast<std::int64_t>(c);
    for (int d = 0; d < D; ++d) {
      cc[d] = static_cast<int>(k % dims_[d]);
      k /= dims_[d];
    }
    for_each_neighbor_run(cc, [&](std::int64_t first, std::int64_t last) {
      std::fill(near_cell.begin() + first, near_cell.begin() + last + 1, char(1));
    });
  }
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nc, 1024), [&](const auto& r) {
    for (std::size_t c = r.begin(); c != r.end(); ++c)
      if (near_cell[c])
        for (std::uint32_t s = cell_start_[c]; s < cell_start_[c + 1]; ++s) near[sorted_[s]] = 1;
  });
  return near;
}

template <int D>
std::size_t NeighborGrid<D>::bytes() const {
  std::size_t buffers = 0;
  for (const auto& b : buf_) buffers += b.capacity();
  return (cell_start_.capacity() + sorted_.capacity() + buffers) * sizeof(std::uint32_t) +
         D * xf_[0].capacity() * sizeof(float);
}

template <int D>
void brute_force_neighbors(const std::vector<Eigen::Matrix<double, D, 1>>& x, const std::vector<char>& need,
                           double radius, NeighborList& out) {
  const std::size_t n = x.size();
  out.offset.assign(n + 1, 0);
  out.index.clear();
  for (std::size_t i = 0; i < n; ++i) {
    if (need[i])
      for (std::size_t j = 0; j < n; ++j)
        if (j != i && (x[j] - x[i]).squaredNorm() < radius * radius) out.index.push_back(static_cast<std::uint32_t>(j));
    out.offset[i + 1] = static_cast<std::uint32_t>(out.index.size());
  }
}

template class NeighborGrid<2>;
template class NeighborGrid<3>;
template void brute_force_neighbors<2>(const std::vector<Eigen::Vector2d>&, const std::vector<char>&, double,
                                       NeighborList&);
template void brute_force_neighbors<3>(const std::vector<Eigen::Vector3d>&, const std::vector<char>&, double,
                                       NeighborList&);

}  // namespace mpsfx::mps
