#include "render/material.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>

namespace mpsfx::render {

Rgb Material::preview_color() const {
  switch (type) {
    case MaterialType::Dielectric: return (-absorption * 0.05f).exp();
    case MaterialType::Conductor: {
      // Normal-incidence reflectance of the complex IOR.
      const Rgb num = (eta - 1.0f).square() + k.square(), den = (eta + 1.0f).square() + k.square();
      return num / den;
    }
    default: return color;
  }
}

const std::vector<std::string>& material_presets() {
  static const std::vector<std::string> names = {"water", "blood", "air",  "viscoelastic", "glass",
                                                 "tissue", "metal", "wall", "floor",        "diffuse"};
  return names;
}

Material material_preset(const std::string& preset) {
  Material m;
  m.preset = preset;
  if (preset == "water") {
    // Pure water: n = 1.333; absorption of red ~0.35/m, green ~0.06/m, blue ~0.015/m (Pope & Fry 1997 order).
    m.type = MaterialType::Dielectric;
    m.ior = 1.333f;
    m.absorption = {0.35f, 0.06f, 0.015f};
    m.priority = 1;
  } else if (preset == "blood") {
    // Whole blood: n ~1.36; haemoglobin absorbs green and blue far more than red. Real blood also scatters
    // strongly; absorption alone is set so that centimetre-sized drops look deep red rather than black.
    m.type = MaterialType::Dielectric;
    m.ior = 1.36f;
    m.absorption = {4.0f, 150.0f, 200.0f};
    m.priority = 1;
  } else if (preset == "air") {
    // Gas bubbles: above liquids in priority, so a bubble carves its liquid and the interface ratio is 1/1.333.
    m.type = MaterialType::Dielectric;
    m.ior = 1.000293f;
    m.priority = 2;
  } else if (preset == "viscoelastic") {
    // A translucent gel: rough refraction and a pale amber interior.
    m.type = MaterialType::Dielectric;
    m.ior = 1.45f;
    m.roughness = 0.35f;
    m.absorption = {3.0f, 6.0f, 16.0f};
    m.priority = 1;
  } else if (preset == "glass") {
    m.type = MaterialType::Dielectric;
    m.ior = 1.5f;
    m.absorption = {0.6f, 0.15f, 0.4f};  // the faint green of soda-lime glass seen edge-on
    m.priority = 3;
  } else if (preset == "tissue") {
    m.type = MaterialType::Plastic;
    m.color = {0.80f, 0.36f, 0.40f};
    m.ior = 1.4f;
    m.roughness = 0.4f;
  } else if (preset == "metal") {
    // Aluminium (complex IOR at ~650/550/450 nm), brushed.
    m.type = MaterialType::Conductor;
    m.eta = {1.657f, 0.880f, 0.521f};
    m.k = {9.224f, 6.270f, 4.837f};
    m.roughness = 0.35f;
  } else if (preset == "wall") {
    m.type = MaterialType::Plastic;
    m.color = {0.55f, 0.56f, 0.58f};
    m.ior = 1.5f;
    m.roughness = 0.6f;
  } else if (preset == "floor") {
    m.type = MaterialType::Diffuse;
    m.color = {0.62f, 0.62f, 0.60f};
    m.checker_color = {0.38f, 0.38f, 0.37f};
    m.checker_size = 0.1f;
  } else if (preset == "diffuse") {
    m.type = MaterialType::Diffuse;
  } else {
    throw std::invalid_argument("unknown material preset \"" + preset + "\"");
  }
  return m;
}

// True if a word of `name` (split at anything but letters) starts with one of `words`: "scalpel_tool" and
// "tools" match "tool"; "chair" does not match "air".
static bool contains(const std::string& name, std::initializer_list<const char*> words) {
  std::vector<std::string> tokens(1);
  for (unsigned char c : name) {
    if (std::isalpha(c)) tokens.back() += static_cast<char>(std::tolower(c));
    else if (!tokens.back().empty()) tokens.emplace_back();
  }
  for (const auto& t : tokens)
    for (const char* w : words)
      if (!t.empty() && t.rfind(w, 0) == 0) return true;
  return false;
}

std::string default_preset(const std::string& name, const std::string& kind) {
  if (contains(name, {"water"})) return "water";
  if (contains(name, {"blood"})) return "blood";
  if (contains(name, {"air", "bubble", "gas"})) return "air";
  if (contains(name, {"visco", "gel", "slime", "goo", "mucus"})) return "viscoelastic";
  if (contains(name, {"tissue", "vessel", "organ", "artery", "vein"})) return "tissue";
  if (contains(name, {"tool", "metal", "scalpel", "needle", "steel"})) return "metal";
  if (contains(name, {"tank", "glass"})) return "glass";
  if (contains(name, {"floor", "ground"})) return "floor";
  if (kind == "fluid") return "water";
  if (kind == "viscoelastic") return "viscoelastic";
  if (kind == "elastic") return "tissue";
  return "wall";
}

static Rgb rgb(const Params& p, const char* key, const Rgb& def, Range r) {
  const auto v = p.numbers(key, std::vector<double>{def[0], def[1], def[2]}, r);
  return {static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2])};
}

Material parse_material(const Params& p, const std::string& name, const std::string& fallback_preset) {
  const std::string preset = p.choice("preset", fallback_preset, material_presets());
  Material m = material_preset(preset);
  m.name = name;
  if (p.has("type")) {
    const std::string t = p.choice("type", {"diffuse", "plastic", "conductor", "dielectric"});
    const MaterialType nt = t == "diffuse"     ? MaterialType::Diffuse
                            : t == "plastic"   ? MaterialType::Plastic
                            : t == "conductor" ? MaterialType::Conductor
                                               : MaterialType::Dielectric;
    if (nt != m.type) {
      // A new type starts from that type's own defaults, not from the preset's unrelated values.
      m = material_preset(nt == MaterialType::Conductor    ? "metal"
                          : nt == MaterialType::Plastic    ? "wall"
                          : nt == MaterialType::Dielectric ? "glass"
                                                           : "diffuse");
      m.name = name;
      m.preset = preset;
      if (nt == MaterialType::Dielectric) { m.absorption = {0, 0, 0}; m.priority = 1; }
    }
  }
  const Range unit = Range::closed(0.0, 1.0);
  switch (m.type) {
    case MaterialType::Diffuse:
    case MaterialType::Plastic:
      m.color = rgb(p, "color", m.color, unit);
      m.checker_color = rgb(p, "checker_color", m.checker_color, unit);
      m.checker_size = static_cast<float>(p.number("checker_size", m.checker_size, Range::non_negative()));
      if (m.type == MaterialType::Plastic) {
        m.ior = static_cast<float>(p.number("ior", m.ior, Range::closed(1.0, 3.0)));
        m.roughness = static_cast<float>(p.number("roughness", m.roughness, Range::closed(0.05, 1.0)));
      }
      break;
    case MaterialType::Conductor:
      m.eta = rgb(p, "eta", m.eta, Range::positive());
      m.k = rgb(p, "k", m.k, Range::non_negative());
      m.roughness = static_cast<float>(p.number("roughness", m.roughness, unit));
      break;
    case MaterialType::Dielectric:
      m.ior = static_cast<float>(p.number("ior", m.ior, Range::closed(1.0, 3.0)));
      m.roughness = static_cast<float>(p.number("roughness", m.roughness, unit));
      m.absorption = rgb(p, "absorption", m.absorption, Range::non_negative());
      m.priority = p.integer("priority", m.priority, Range::closed(0, 100));
      break;
  }
  p.finish();
  return m;
}

}  // namespace mpsfx::render
