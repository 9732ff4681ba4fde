#pragma once
// The scene's "surface_tension" and "bubble" blocks: parsing (called by parse_scene) and the force models they
// add to a solver.
#include "sim/mps/solver.h"
#include "sim/mps/surface_tension.h"
#include "sim/mps/water_screen.h"
#include "sim/scene/scene.h"
#include "sim/util/params.h"

namespace mpsfx {

// Reads /surface_tension and /bubble into s (materials and solver must be read already). Throws InputError.
void read_interfaces(const Params& root, SceneSpec& s);

mps::SurfaceTensionSettings surface_tension_settings(const SceneSpec& s);
mps::WaterScreenSettings water_screen_settings(const SceneSpec& s);
// Per material: 1 for the bubble block's gas materials.
std::vector<char> gas_materials(const SceneSpec& s);

// Adds the scene's surface tension and water-screen models to the solver; returns the water screen (owned by
// the solver) or nullptr when the scene has no bubble block.
template <int D>
mps::WaterScreen<D>* attach_interface_models(const SceneSpec& s, mps::MpsSolver<D>& solver);

}  // namespace mpsfx
