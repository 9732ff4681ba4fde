#pragma once
// Voxel-wise operations on the signed fields of one frame (all on voxel_transform(dx), negative inside):
// how materials meet, and the 2D slab's faces. Cheap (no OpenVDB tool templates).
#include <vector>

#include <Eigen/Core>

#include "surface/grid.h"

namespace mpsfx::surface {

// Where materials meet, each keeps the part where it is the nearer one, and a thin gap between them (both
// within `gap` of their surfaces) is shared out the same way:
//   psi_m = max( min(phi_m, min_j max(phi_m, phi_j) - gap), max_j (phi_m - phi_j) / 2 )
// Away from others psi_m = phi_m. Where m and j overlap or nearly touch, the boundary is phi_m = phi_j for both,
// so the water's cavity and the bubble's surface are the same surface met from both sides (a plain CSG
// difference leaves a void wherever two reconstructed surfaces do not coincide exactly). Values stay
// 1-Lipschitz. Applied to the active voxels of phi_m; the others' inactive voxels read as their background.
// Overlaps and gaps must be thinner than the narrow band (true of neighbouring materials).
void split_at_interfaces(FloatGrid& phi_m, const std::vector<const FloatGrid*>& others, float gap);

// phi = max(phi, |z| - half_depth) on the active voxels: keeps the slab |z| <= half_depth. For fields whose
// active region covers the slab faces (the mc field of extruded particles).
void field_clip_to_slab(FloatGrid& phi, double half_depth);

// Throws std::invalid_argument unless every position is finite and lies, with `reach` (m) around it, within
// 2^30 voxels of size dx of the origin: OpenVDB indexes voxels with 32-bit coordinates, and converting an
// out-of-range or NaN coordinate to int is undefined behaviour.
void check_index_range(const std::vector<Eigen::Vector3f>& positions, double dx, double reach);

}  // namespace mpsfx::surface
