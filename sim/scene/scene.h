#pragma once
// The simulator's view of a scene file (scenes/SCHEMA.md): parsed, validated, with every default filled in.
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "sim/mps/particles.h"
#include "sim/mps/solver.h"
#include "sim/util/params.h"

namespace mpsfx {

struct BoxSpec {
  Eigen::Vector3d min = Eigen::Vector3d::Zero(), max = Eigen::Vector3d::Zero();  // z = 0 in 2D
};

struct MaterialSpec {
  std::string name;
  std::string kind = "fluid";
  double density = 1000.0;
  double viscosity = 0.0;  // dynamic, Pa s
};

struct FluidBlock {
  std::string material;
  enum class Shape { Box, Sphere };  // "box" or "sphere" (a disk in 2D)
  Shape shape = Shape::Box;
  BoxSpec box;                       // the box, or the sphere's bounding box
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double radius = 0.0;
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
};

struct WallBlock {
  enum class Shape { Tank, Box };
  std::string name;
  Shape shape = Shape::Tank;
  BoxSpec box;
  bool open_top = true;
  int layers = 3;
  bool slip = false;
};

// "surface_tension" block (sim/mps/surface_tension.h).
struct SurfaceTensionSpec {
  std::string model = "none";  // "none", "nomura2001", "csf_brackbill1992"
  double sigma = 0.0728;
  std::vector<std::string> liquid;
  double radius = 0.0;         // l0 units
  double dt_factor = 0.5;
  bool smooth_curvature = true;
  std::string interface_layers = "both";  // nomura2001 only: "both" or "liquid"
  std::string free_surface_curvature = "colour";  // csf_brackbill1992 only: "colour" or "fit"
};

// "bubble" block: gas/liquid roles, water screen and rupture (sim/mps/water_screen.h), per-frame metrics CSV.
struct BubbleSpec {
  bool enabled = false;
  std::vector<std::string> gas, liquid;
  std::string rupture = "laplace_capacity";  // or "none"
  bool escape = true;
  double cluster_link = 1.5;  // l0 units
};

struct SceneSpec {
  std::string file;  // as given
  std::string name;
  int dimension = 2;
  double l0 = 0.0;
  Eigen::Vector3d gravity = Eigen::Vector3d::Zero();
  BoxSpec domain;
  double end_time = 1.0;
  double fps = 30.0;
  std::vector<MaterialSpec> materials;  // fluid materials (alphabetical), then one per wall block
  std::vector<FluidBlock> fluids;
  std::vector<WallBlock> walls;
  mps::SolverSettings solver;
  SurfaceTensionSpec surface_tension;
  BubbleSpec bubble;
  nlohmann::json json;  // the whole file
};

// Reads and validates a scene file; throws InputError (file, JSON path, reason).
SceneSpec load_scene(const std::filesystem::path& file);
// Same, from parsed parameters (tests, and scenes built in code). Blocks owned by later layers ("surface",
// "render") are not read here.
SceneSpec parse_scene(const Params& root);

// A material's or wall's name as it stands in output file names (surface meshes "<name>_NNNN.ply", walls'
// "solid_<name>_NNNN.ply"): every character other than a letter, a digit, '-' and '_' becomes '_' ("unnamed" for "").
// parse_scene rejects names that would share a file this way.
std::string file_safe_name(const std::string& name);

// Index of a material by name, or -1.
int material_index(const SceneSpec& s, const std::string& name);

std::vector<mps::MaterialProps> material_props(const SceneSpec& s);

// Particles of the scene's fluid blocks and walls on the global lattice x = (k + 1/2) l0.
// Later fluid blocks replace earlier ones where they overlap; walls replace fluid.
template <int D>
mps::Particles<D> build_particles(const SceneSpec& s);

}  // namespace mpsfx
