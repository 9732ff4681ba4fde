#pragma once
// Surface and volume appearance of one scene material (a fluid, a wall, a tool, the floor), shared by both
// renderers. Dielectrics are closed volumes: IOR, Beer–Lambert absorption inside, and a priority for nested
// dielectrics (Schmidt & Budge 2002): where volumes overlap (an air bubble inside water, water touching a glass
// tank) the higher priority owns the overlap, and an interface's IOR ratio is that of the two media meeting there.
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sim/util/params.h"

namespace mpsfx::render {

using Rgb = Eigen::Array3f;

enum class MaterialType {
  Diffuse,     // Lambert
  Plastic,     // glossy diffuse: GGX dielectric coat over a Lambert base
  Conductor,   // metal: GGX (or mirror at roughness 0) with complex-IOR Fresnel
  Dielectric,  // glass, liquids: smooth or rough (GGX) refraction, Beer–Lambert absorption inside
};

struct Material {
  std::string name;
  std::string preset;
  MaterialType type = MaterialType::Diffuse;
  Rgb color{0.8f, 0.8f, 0.8f};          // diffuse / plastic base albedo
  Rgb checker_color{0.8f, 0.8f, 0.8f};  // second colour of a world-space checkerboard (diffuse / plastic)
  float checker_size = 0.0f;            // checker square edge, m; 0: plain colour
  float ior = 1.5f;                     // dielectric index, or the plastic coat's
  float roughness = 0.0f;               // perceptual; GGX alpha = roughness^2
  Rgb absorption{0.0f, 0.0f, 0.0f};     // 1/m (dielectric interior)
  Rgb eta{1.0f, 1.0f, 1.0f}, k{0.0f, 0.0f, 0.0f};  // conductor complex IOR per RGB channel
  int priority = 0;                     // nested dielectrics: the higher one owns overlaps

  float alpha() const { return roughness * roughness; }
  bool transmissive() const { return type == MaterialType::Dielectric; }
  // Base colour at a world position (checkerboard included).
  Rgb albedo_at(const Eigen::Vector3f& p) const {
    if (checker_size <= 0.0f) return color;
    const long ix = static_cast<long>(std::floor(p.x() / checker_size));
    const long iy = static_cast<long>(std::floor(p.y() / checker_size));
    const long iz = static_cast<long>(std::floor(p.z() / checker_size));
    return ((ix + iy + iz) & 1) ? checker_color : color;
  }
  // A single colour the preview uses for the surface (dielectrics: the colour of light through 5 cm).
  Rgb preview_color() const;
};

// Presets, by name: water, blood, air, viscoelastic, glass, tissue, metal, wall, floor, diffuse.
const std::vector<std::string>& material_presets();
Material material_preset(const std::string& preset);  // std::invalid_argument for an unknown name
// The preset a material gets when the render block does not say: by a word of its name first ("water", "blood",
// "air"/"bubble", "visco"/"gel"/"slime", "tissue"/"vessel", "tool"/"metal", "tank"/"glass", "floor"), then by kind
// ("fluid" -> water, "viscoelastic" -> viscoelastic, "elastic" -> tissue, anything else -> wall).
std::string default_preset(const std::string& name, const std::string& kind);

// Reads one `render.materials.<name>` object over a preset (its own "preset" key, else `fallback_preset`).
// Keys that do not apply to the resulting type are errors, like unknown keys.
Material parse_material(const Params& p, const std::string& name, const std::string& fallback_preset);

}  // namespace mpsfx::render
