#pragma once
// Rigid geometry of a scene (tank, walls, later tools) emitted from its definition rather than reconstructed
// from wall particles: DIR/mesh/solid_<name>_NNNN.ply. Each solid is a closed triangle mesh (watertight once
// coincident vertices are welded: faces keep their own vertices so flat faces shade flat) in the scene's frame,
// moved by the solid's transform at that frame.
//
// What is emitted (t = surface.solid_thickness):
//   box           the solid box min..max
//   tank          a container whose inner faces are the box min..max with walls of thickness t outside it; an
//                 open top (default) leaves a rim flush with max.y; a closed tank is a box shell with a cavity
//   2D scenes     the same cross-sections extruded over the slab |z| <= slab_depth/2, capped at both ends
//                 (a 2D tank is a U-shaped channel: no front or back wall, so the slab of fluid stays visible)
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "surface/mesh.h"

namespace mpsfx {
struct Manifest;
}

namespace mpsfx::surface {

struct SolidDef {
  enum class Shape { Box, Tank };
  std::string name;
  Shape shape = Shape::Box;
  Eigen::Vector3d min = Eigen::Vector3d::Zero(), max = Eigen::Vector3d::Zero();  // 2D: z from the slab
  bool open_top = true;
  bool extruded = false;  // from a 2D scene: walls only in x and y, capped at z = min.z, max.z
};

// The scene's "walls" (shape, min, max, open_top; the simulator owns and validates the rest of each entry).
// Errors name the scene file and the JSON path.
std::vector<SolidDef> solids_from_scene(const nlohmann::json& scene, const std::string& scene_file, int dimension,
                                        double slab_depth);

TriangleMesh solid_mesh(const SolidDef& solid, double thickness);

// The solid's rigid transform at a frame: manifest.extra["solid_transforms"]["<frame>"]["<name>"] as 16 numbers
// (row-major 4x4), identity when absent. Moving solids (later issues) write it; throws InputError naming the
// manifest if it is present but malformed.
Eigen::Matrix4d solid_transform(const Manifest& manifest, int frame, const std::string& name);

}  // namespace mpsfx::surface
