#include "sim/mps/particles.h"

namespace mpsfx::mps {

template <int D>
void Particles<D>::push_back(const Vec& pos, const Vec& vel, ParticleType t, std::uint16_t mat) {
  x.push_back(pos);
  v.push_back(vel);
  p.push_back(0.0);
  n.push_back(0.0);
  type.push_back(t);
  material.push_back(mat);
  id.push_back(static_cast<std::uint32_t>(id.size()));
  for (auto& [name, a] : scalars) a.push_back(0.0);
}

template <class T>
static void gather_one(std::vector<T>& a, const std::vector<std::uint32_t>& order) {
  std::vector<T> out(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) out[i] = a[order[i]];
  a.swap(out);
}

template <int D>
void Particles<D>::gather(const std::vector<std::uint32_t>& order) {
  gather_one(x, order);
  gather_one(v, order);
  gather_one(p, order);
  gather_one(n, order);
  gather_one(type, order);
  gather_one(material, order);
  gather_one(id, order);
  for (auto& [name, a] : scalars) gather_one(a, order);
}

template <int D>
std::vector<double>& Particles<D>::scalar(const std::string& name) {
  auto it = scalars.find(name);
  if (it == scalars.end()) it = scalars.emplace(name, std::vector<double>(size(), 0.0)).first;
  return it->second;
}

template <int D>
void Particles<D>::to_frame(ParticleFrame& f) const {
  f.dimension = D;
  f.scalars.clear();
  f.resize(size());
  for (std::size_t i = 0; i < size(); ++i) {
    Eigen::Vector3f xp = Eigen::Vector3f::Zero(), vp = Eigen::Vector3f::Zero();
    for (int k = 0; k < D; ++k) {
      xp[k] = static_cast<float>(x[i][k]);
      vp[k] = static_cast<float>(v[i][k]);
    }
    f.position[i] = xp;
    f.velocity[i] = vp;
    f.pressure[i] = static_cast<float>(p[i]);
    f.number_density[i] = static_cast<float>(n[i]);
    f.material[i] = material[i];
    f.type[i] = static_cast<std::uint8_t>(type[i]);
    f.id[i] = id[i];
  }
  for (const auto& [name, a] : scalars) {
    auto& out = f.scalars[name];
    out.resize(size());
    for (std::size_t i = 0; i < size(); ++i) out[i] = static_cast<float>(a[i]);
  }
}

template struct Particles<2>;
template struct Particles<3>;

}  // namespace mpsfx::mps
