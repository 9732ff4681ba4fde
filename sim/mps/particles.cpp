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
void Particles<D>::to_frame(ParticleFrame& f, const std::vector<char>* keep) const {
  std::vector<std::size_t> rows;
  rows.reserve(size());
  for (std::size_t i = 0; i < size(); ++i)
    if (!keep || (*keep)[i]) rows.push_back(i);
  f.dimension = D;
  f.scalars.clear();
  f.resize(rows.size());
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const std::size_t i = rows[r];
    Eigen::Vector3f xp = Eigen::Vector3f::Zero(), vp = Eigen::Vector3f::Zero();
    for (int k = 0; k < D; ++k) {
      xp[k] = static_cast<float>(x[i][k]);
      vp[k] = static_cast<float>(v[i][k]);
    }
    f.position[r] = xp;
    f.velocity[r] = vp;
    f.pressure[r] = static_cast<float>(p[i]);
    f.number_density[r] = static_cast<float>(n[i]);
    f.material[r] = material[i];
    f.type[r] = static_cast<std::uint8_t>(type[i]);
    f.id[r] = id[i];
  }
  for (const auto& [name, a] : scalars) {
    auto& out = f.scalars[name];
    out.resize(rows.size());
    for (std::size_t r = 0; r < rows.size(); ++r) out[r] = static_cast<float>(a[rows[r]]);
  }
}

template struct Particles<2>;
template struct Particles<3>;

}  // namespace mpsfx::mps
