#pragma once
// MPS weight function and the constants that the operators take from the initial lattice
// (Koshizuka & Oka 1996, Nucl. Sci. Eng. 123:421).
#include <cmath>

namespace mpsfx::mps {

// w(r) = re/r - 1 for 0 < r < re, else 0. Unbounded at r -> 0 by design: it keeps particles apart.
inline double weight(double r, double re) { return (r > 0.0 && r < re) ? re / r - 1.0 : 0.0; }

// Sums over a perfect square (2D) or cubic (3D) lattice of spacing l0 around one particle, excluding itself.
struct LatticeConstants {
  double re = 0.0;      // influence radius, m
  double n0 = 0.0;      // sum of w: the reference particle number density
  double lambda = 0.0;  // sum w r^2 / sum w: the Laplacian's variance correction
  int count0 = 0;       // neighbours inside re (for the neighbour-count surface test)
  double hl_norm = 0.0; // sum (re / r): normalises the higher-order Laplacian so a quadratic is exact
};

// re_over_l0: influence radius in units of l0 (e.g. 2.1).
LatticeConstants lattice_constants(int dimension, double l0, double re_over_l0);

}  // namespace mpsfx::mps
