#pragma once
// The smooth scalar field of the `mc` method: Zhu & Bridson 2005, "Animating sand as a fluid", section 4.2:
//   phi(x) = |x - xbar(x)| - rbar(x),  xbar = sum_i w_i x_i,  w_i = k(|x - x_i| / R) / sum_j k(|x - x_j| / R),
//   k(s) = max(0, 1 - s^2)^3,
// with one radius r for all particles (rbar = r). Negative inside. Unlike the union of spheres it averages the
// neighbourhood, so a flat lattice gives a flat surface without filtering. (Yu & Turk 2013 add anisotropic
// kernels on top of this; not built here.)
#include <vector>

#include <Eigen/Core>

#include "surface/grid.h"

namespace mpsfx::surface {

// phi sampled at the voxel centres of a sparse grid (voxel size dx, voxel_transform) wherever some particle
// lies within R; inactive elsewhere with background R (an upper bound of phi). Positions and radii in metres.
// Work: each particle visits the ~(4/3) pi (R/dx)^3 voxels of its support, gathered leaf by leaf in parallel.
FloatGrid::Ptr sample_zhu_bridson(const std::vector<Eigen::Vector3f>& points, double r, double R, double dx);

// The same field at one point from an explicit particle list (brute force); used to calibrate r and by tests.
// Returns +infinity where no particle lies within R.
double zhu_bridson_at(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& x, double r, double R);

}  // namespace mpsfx::surface
