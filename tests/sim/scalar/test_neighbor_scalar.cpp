// The neighbour search as built for targets other than x86-64 (portable loop only), compiled on this machine from
// the same source with MPSFX_SCALAR_NEIGHBOR_SEARCH: its lists must equal the brute force's as in tests_sim.
#include "neighbor_checks.h"

TEST(NeighborGridScalar, EqualsBruteForce2D) { mpsfx::test::check_neighbors<2>(1); }
TEST(NeighborGridScalar, EqualsBruteForce3D) { mpsfx::test::check_neighbors<3>(2); }
TEST(NeighborGridScalar, PairsWithinFloatRoundingOfTheRadiusAreDecidedInDouble) {
  mpsfx::test::check_pairs_at_the_radius();
}
