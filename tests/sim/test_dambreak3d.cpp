// 3D dam break, scenes/dambreak_3d.json (8000 fluid particles), 1 s.
#include "dambreak3d_check.h"

TEST(DamBreak3D, OneSecondStable8k) { mpsfx::test::check_dambreak3d("scenes/dambreak_3d.json"); }
