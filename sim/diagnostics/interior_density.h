#pragma once
// The incompressibility measure of the validations: the mean number density n/n0 of the fluid particles away from a
// free surface (n > 0.97 n0), optionally narrowed to some of them (the liquid of a two-phase scene).
#include <cstddef>

#include "sim/mps/particles.h"

namespace mpsfx {

// Mean n/n0 over the fluid particles i with n_i > 0.97 n0 and keep(i); 0 when there are none.
template <int D, class Keep>
double interior_mean_density(const mps::Particles<D>& p, double n0, Keep&& keep) {
  double sum = 0.0;
  std::size_t cnt = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (p.type[i] == ParticleType::Fluid && p.n[i] > 0.97 * n0 && keep(i)) {
      sum += p.n[i];
      ++cnt;
    }
  return cnt > 0 ? sum / (double(cnt) * n0) : 0.0;
}

template <int D>
double interior_mean_density(const mps::Particles<D>& p, double n0) {
  return interior_mean_density(p, n0, [](std::size_t) { return true; });
}

}  // namespace mpsfx
