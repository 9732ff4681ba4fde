// Long validation (ctest -L long): the 64k-particle 3D dam break, scenes/dambreak_3d_fine.json, 1 s.
#include "dambreak3d_check.h"

TEST(DamBreak3DLong, OneSecondStable64k) { mpsfx::test::check_dambreak3d("scenes/dambreak_3d_fine.json", 16); }
