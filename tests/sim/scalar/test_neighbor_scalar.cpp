// The neighbour search's portable loop (targets without SSE2), compiled on this machine from the same source
// with MPSFX_SCALAR_NEIGHBOR_SEARCH: its lists must equal the brute force's as the SIMD path's do (tests_sim).
#include "neighbor_checks.h"

TEST(NeighborGridScalar, EqualsBruteForce2D) { mpsfx::test::check_neighbors<2>(1); }
TEST(NeighborGridScalar, EqualsBruteForce3D) { mpsfx::test::check_neighbors<3>(2); }
TEST(NeighborGridScalar, PairsWithinFloatRoundingOfTheRadiusAreDecidedInDouble) {
  mpsfx::test::check_pairs_at_the_radius();
}
