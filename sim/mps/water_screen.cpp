#include "sim/mps/water_screen.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "sim/diagnostics/bubble_metrics.h"

namespace mpsfx::mps {

template <int D>
void WaterScreen<D>::after_step(MpsSolver<D>& solver) {
  const Particles<D>& p = solver.particles();
  const auto& surface = solver.surface_flags();   // liquid: free surface (Dirichlet)
  const auto& exposed = solver.exposed_flags();   // gas: in contact with the atmosphere
  const auto& nl = solver.neighbors();
  const std::size_t n = p.size();
  const double re = solver.lattice_n().re, re2 = re * re;
  auto is = [&](const std::vector<char>& set, std::size_t i) {
    return p.type[i] == ParticleType::Fluid && p.material[i] < set.size() && set[p.material[i]];
  };
  std::vector<char> gas(n, 0);
  for (std::size_t i = 0; i < n; ++i) gas[i] = is(s_.gas, i);
  int count = 0;
  const auto label = label_clusters(p, gas, s_.cluster_link * l0_, count);
  if (count == 0) return;

  // A film faces the atmosphere: no fluid particle above it (+y is up) within a column half an l0 wide. A liquid
  // particle at a bubble's interface deep in the tank can fail the free-surface test when the interface spreads;
  // with the whole water column above it, it is not a screen (taking it for one burst bubbles mid-rise).
  std::vector<std::uint32_t> fluid;
  for (std::size_t i = 0; i < n; ++i)
    if (p.type[i] == ParticleType::Fluid) fluid.push_back(static_cast<std::uint32_t>(i));
  const double half = 0.5 * l0_;
  auto open_sky = [&](std::size_t i) {
    for (const auto j : fluid) {
      if (j == i || p.x[j][1] <= p.x[i][1] + half) continue;
      Vec d = p.x[j] - p.x[i];
      d[1] = 0.0;
      if (d.squaredNorm() < half * half) return false;
    }
    return true;
  };

  // Screen particles and the clusters they cover.
  std::vector<std::size_t> screen_of(count, 0), members(count, 0);
  std::vector<double> psum(count, 0.0);
  std::vector<std::size_t> pcount(count, 0);
  std::vector<char> next_to_screen(n, 0);
  screen_ = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (label[i] >= 0) {
      ++members[label[i]];
      if (!surface[i]) { psum[label[i]] += p.p[i]; ++pcount[label[i]]; }
    }
    if (!is(s_.liquid, i) || i >= surface.size() || !surface[i] || i + 1 >= nl.offset.size()) continue;
    if (!open_sky(i)) continue;
    bool covers = false;
    for (auto k = nl.begin(i); k < nl.end(i); ++k) {
      const auto j = nl.index[k];
      if (label[j] < 0 || (p.x[j] - p.x[i]).squaredNorm() >= re2) continue;
      covers = true;
      next_to_screen[j] = 1;
      ++screen_of[label[j]];
    }
    screen_ += covers;
  }

  std::vector<char> burst_now(count, 0);
  if (s_.rupture == WaterScreenSettings::Rupture::LaplaceCapacity)
    for (int c = 0; c < count; ++c) {
      if (screen_of[c] == 0 || pcount[c] == 0) continue;
      const double vol = double(members[c]) * std::pow(l0_, D);
      const double R = D == 2 ? std::sqrt(vol / std::numbers::pi) : std::cbrt(3.0 * vol / (4.0 * std::numbers::pi));
      const double capacity = 2.0 * s_.sigma * (D - 1) / R;
      const double p_in = psum[c] / double(pcount[c]);
      if (p_in > capacity) {
        burst_now[c] = 1;
        if (burst_time_ < 0) burst_time_ = solver.time();
        events_.push_back({solver.time(), "burst", members[c], p_in, capacity});
        for (std::size_t i = 0; i < n; ++i)
          if (label[i] == c) burst_ids_.push_back(p.id[i]);
      }
    }
  std::sort(burst_ids_.begin(), burst_ids_.end());
  burst_ids_.erase(std::unique(burst_ids_.begin(), burst_ids_.end()), burst_ids_.end());

  if (!s_.escape) return;
  std::size_t left = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (label[i] < 0) continue;
    // Exposed gas leaves when the atmosphere is really next to it: a free-surface liquid neighbour (the edge of a
    // hole in the screen, or the open surface), or no liquid around it and nothing above it (open sky). A gas
    // particle that fails the free-surface test deep in the liquid (a spread-out interface) has neither and stays;
    // so does one in the middle of a bubble wider than 2 r_e (no liquid within r_e, but gas and water above it:
    // at l0/4 such particles were counted as escaped with the bubble 28 mm under the surface).
    bool open_air = i < exposed.size() && exposed[i];
    if (open_air) {
      bool liquid_near = false, atmosphere = false;
      for (auto k = nl.begin(i); k < nl.end(i); ++k) {
        const auto j = nl.index[k];
        if (!is(s_.liquid, j) || (p.x[j] - p.x[i]).squaredNorm() >= re2) continue;
        liquid_near = true;
        atmosphere = atmosphere || (surface[j] && open_sky(j));
      }
      open_air = atmosphere || (!liquid_near && open_sky(i));
    }
    const bool through_film =
        next_to_screen[i] && (burst_now[label[i]] || std::binary_search(burst_ids_.begin(), burst_ids_.end(), p.id[i]));
    if (open_air || through_film) {
      solver.mark_for_removal(i);
      ++left;
    }
  }
  if (left) {
    escaped_ += left;
    events_.push_back({solver.time(), "escape", left, 0.0, 0.0});
  }
}

template class WaterScreen<2>;
template class WaterScreen<3>;

}  // namespace mpsfx::mps
