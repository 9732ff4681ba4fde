#pragma once
// Particle state as a structure of arrays. Core attributes are members (the solver's hot loops index them
// directly); extra per-particle scalars live in `scalars` by name and travel to the cache under that name.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sim/cache/frame.h"

namespace mpsfx::mps {

template <int D>
struct Particles {
  using Vec = Eigen::Matrix<double, D, 1>;

  std::vector<Vec> x;                   // position, m
  std::vector<Vec> v;                   // velocity, m/s
  std::vector<double> p;                // pressure, Pa
  std::vector<double> n;                // particle number density (re of the number density)
  std::vector<ParticleType> type;
  std::vector<std::uint16_t> material;
  std::vector<std::uint32_t> id;        // stable through reordering and removal
  std::map<std::string, std::vector<double>> scalars;

  std::size_t size() const { return x.size(); }
  void push_back(const Vec& pos, const Vec& vel, ParticleType t, std::uint16_t mat);
  // new[i] = old[order[i]] for every attribute; order may be shorter than size() (drops the rest).
  void gather(const std::vector<std::uint32_t>& order);
  std::vector<double>& scalar(const std::string& name);  // created (zeros) on first use

  // Copy into a cache frame (float precision, z = 0 in 2D); with `keep`, only the particles i with keep[i] != 0.
  void to_frame(ParticleFrame& f, const std::vector<char>* keep = nullptr) const;
};

}  // namespace mpsfx::mps
