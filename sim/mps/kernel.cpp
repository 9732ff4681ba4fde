#include "sim/mps/kernel.h"

#include <stdexcept>

namespace mpsfx::mps {

LatticeConstants lattice_constants(int dimension, double l0, double re_over_l0) {
  if (dimension != 2 && dimension != 3) throw std::invalid_argument("dimension must be 2 or 3");
  LatticeConstants c;
  c.re = re_over_l0 * l0;
  const int k = static_cast<int>(std::ceil(re_over_l0)) + 1;
  double sum_w = 0.0, sum_wr2 = 0.0;
  const int kz = dimension == 3 ? k : 0;
  for (int ix = -k; ix <= k; ++ix)
    for (int iy = -k; iy <= k; ++iy)
      for (int iz = -kz; iz <= kz; ++iz) {
        if (ix == 0 && iy == 0 && iz == 0) continue;
        const double r = l0 * std::sqrt(double(ix * ix + iy * iy + iz * iz));
        const double w = weight(r, c.re);
        if (w <= 0.0) continue;
        sum_w += w;
        sum_wr2 += w * r * r;
        c.hl_norm += c.re / r;
        ++c.count0;
      }
  c.n0 = sum_w;
  c.lambda = sum_wr2 / sum_w;
  return c;
}

}  // namespace mpsfx::mps
