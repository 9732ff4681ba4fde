#include "render/mesh.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fmt/format.h>

#include "sim/util/atomic_file.h"
#include "sim/util/error.h"

namespace fs = std::filesystem;

namespace mpsfx::render {

Eigen::AlignedBox3f TriMesh::bounds() const {
  Eigen::AlignedBox3f b;
  for (const auto& p : positions) b.extend(p);
  return b;
}

void TriMesh::append(const TriMesh& o) {
  const auto base = static_cast<std::uint32_t>(positions.size());
  positions.insert(positions.end(), o.positions.begin(), o.positions.end());
  normals.insert(normals.end(), o.normals.begin(), o.normals.end());
  for (const auto& t : o.triangles) triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
}

void compute_vertex_normals(TriMesh& m) {
  m.normals.assign(m.positions.size(), Eigen::Vector3f::Zero());
  for (const auto& t : m.triangles) {
    // The unnormalised cross product weights each face by twice its area.
    const Eigen::Vector3f n = (m.positions[t[1]] - m.positions[t[0]]).cross(m.positions[t[2]] - m.positions[t[0]]);
    for (auto i : t) m.normals[i] += n;
  }
  for (auto& n : m.normals) {
    const float l = n.norm();
    n = l > 0.0f ? Eigen::Vector3f(n / l) : Eigen::Vector3f::UnitY();
  }
}

namespace {

enum class Scalar { I8, U8, I16, U16, I32, U32, F32, F64 };

int scalar_size(Scalar s) {
  switch (s) {
    case Scalar::I8: case Scalar::U8: return 1;
    case Scalar::I16: case Scalar::U16: return 2;
    case Scalar::I32: case Scalar::U32: case Scalar::F32: return 4;
    case Scalar::F64: return 8;
  }
  return 0;
}

bool parse_scalar(const std::string& t, Scalar& s) {
  if (t == "char" || t == "int8") s = Scalar::I8;
  else if (t == "uchar" || t == "uint8") s = Scalar::U8;
  else if (t == "short" || t == "int16") s = Scalar::I16;
  else if (t == "ushort" || t == "uint16") s = Scalar::U16;
  else if (t == "int" || t == "int32") s = Scalar::I32;
  else if (t == "uint" || t == "uint32") s = Scalar::U32;
  else if (t == "float" || t == "float32") s = Scalar::F32;
  else if (t == "double" || t == "float64") s = Scalar::F64;
  else return false;
  return true;
}

struct Property {
  std::string name;
  bool list = false;
  Scalar count_type = Scalar::U8, type = Scalar::F32;
};

struct Element {
  std::string name;
  std::size_t count = 0;
  std::vector<Property> props;
};

// Reads scalars from the body, binary little-endian or ASCII, with bounds checks.
class BodyReader {
public:
  BodyReader(const std::string& data, std::size_t pos, bool ascii, const std::string& file)
      : data_(data), pos_(pos), ascii_(ascii), file_(file) {}

  double read(Scalar s, const std::string& where) {
    if (ascii_) return read_ascii(where);
    const int n = scalar_size(s);
    if (pos_ + n > data_.size()) throw InputError(file_, where, "file ends early (truncated)");
    const char* p = data_.data() + pos_;
    pos_ += n;
    switch (s) {
      case Scalar::I8: { std::int8_t v; std::memcpy(&v, p, 1); return v; }
      case Scalar::U8: { std::uint8_t v; std::memcpy(&v, p, 1); return v; }
      case Scalar::I16: { std::int16_t v; std::memcpy(&v, p, 2); return v; }
      case Scalar::U16: { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
      case Scalar::I32: { std::int32_t v; std::memcpy(&v, p, 4); return v; }
      case Scalar::U32: { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
      case Scalar::F32: { float v; std::memcpy(&v, p, 4); return v; }
      case Scalar::F64: { double v; std::memcpy(&v, p, 8); return v; }
    }
    return 0.0;
  }

private:
  double read_ascii(const std::string& where) {
    while (pos_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
    if (pos_ >= data_.size()) throw InputError(file_, where, "file ends early (truncated)");
    const char* begin = data_.c_str() + pos_;
    char* end = nullptr;
    const double v = std::strtod(begin, &end);
    if (end == begin) throw InputError(file_, where, "expected a number");
    pos_ += static_cast<std::size_t>(end - begin);
    return v;
  }
  const std::string& data_;
  std::size_t pos_;
  bool ascii_;
  const std::string& file_;
};

TriMesh read_ply(const fs::path& path) {
  const std::string file = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(file, "", "cannot open mesh file");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string data = ss.str();

  // Header: ASCII lines up to "end_header".
  std::size_t pos = 0;
  auto next_line = [&](std::string& line) {
    const std::size_t e = data.find('\n', pos);
    if (e == std::string::npos) throw InputError(file, "header", "no end_header line (not a PLY file, or truncated)");
    line = data.substr(pos, e - pos);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    pos = e + 1;
  };
  std::string line;
  next_line(line);
  if (line != "ply") throw InputError(file, "header", "not a PLY file (first line is not \"ply\")");
  bool ascii = false, have_format = false;
  std::vector<Element> elements;
  for (int lineno = 2;; ++lineno) {
    next_line(line);
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    const std::string where = fmt::format("header line {}", lineno);
    if (word == "end_header") break;
    if (word == "comment" || word == "obj_info" || word.empty()) continue;
    if (word == "format") {
      std::string f;
      ls >> f;
      if (f == "ascii") ascii = true;
      else if (f != "binary_little_endian")
        throw InputError(file, where, "unsupported PLY format \"" + f + "\" (binary_little_endian or ascii)");
      have_format = true;
    } else if (word == "element") {
      Element e;
      long long count = -1;
      ls >> e.name >> count;
      if (!ls || count < 0) throw InputError(file, where, "malformed element line");
      e.count = static_cast<std::size_t>(count);
      elements.push_back(e);
    } else if (word == "property") {
      if (elements.empty()) throw InputError(file, where, "property before any element");
      Property p;
      std::string t;
      ls >> t;
      if (t == "list") {
        std::string ct, it;
        ls >> ct >> it >> p.name;
        p.list = true;
        if (!parse_scalar(ct, p.count_type) || !parse_scalar(it, p.type))
          throw InputError(file, where, "unknown list property types");
      } else {
        ls >> p.name;
        if (!parse_scalar(t, p.type)) throw InputError(file, where, "unknown property type \"" + t + "\"");
      }
      if (p.name.empty()) throw InputError(file, where, "property without a name");
      elements.back().props.push_back(p);
    } else {
      throw InputError(file, where, "unexpected header keyword \"" + word + "\"");
    }
  }
  if (!have_format) throw InputError(file, "header", "no format line");

  TriMesh mesh;
  bool have_normals = false;
  BodyReader body(data, pos, ascii, file);
  for (const Element& e : elements) {
    const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
    int ix[6] = {-1, -1, -1, -1, -1, -1};
    const char* names[6] = {"x", "y", "z", "nx", "ny", "nz"};
    int list_prop = -1;
    for (std::size_t k = 0; k < e.props.size(); ++k) {
      for (int c = 0; c < 6; ++c)
        if (!e.props[k].list && e.props[k].name == names[c]) ix[c] = static_cast<int>(k);
      if (e.props[k].list && (e.props[k].name == "vertex_indices" || e.props[k].name == "vertex_index"))
        list_prop = static_cast<int>(k);
    }
    if (is_vertex) {
      if (ix[0] < 0 || ix[1] < 0 || ix[2] < 0) throw InputError(file, "header", "vertex element lacks x, y or z");
      have_normals = ix[3] >= 0 && ix[4] >= 0 && ix[5] >= 0;
      mesh.positions.reserve(e.count);
      if (have_normals) mesh.normals.reserve(e.count);
    }
    if (is_face && list_prop < 0 && e.count > 0)
      throw InputError(file, "header", "face element has no vertex_indices list");
    double v[6];
    for (std::size_t i = 0; i < e.count; ++i) {
      for (std::size_t k = 0; k < e.props.size(); ++k) {
        const Property& p = e.props[k];
        const auto where = [&] { return fmt::format("element {} #{}", e.name, i); };
        if (!p.list) {
          const double x = body.read(p.type, e.name);
          for (int c = 0; c < 6; ++c)
            if (ix[c] == static_cast<int>(k)) v[c] = x;
          continue;
        }
        const double nd = body.read(p.count_type, e.name);
        if (!(nd >= 0) || nd > 1e6) throw InputError(file, where(), "bad list length");
        const auto n = static_cast<std::size_t>(nd);
        std::vector<std::uint32_t> idx(n);
        for (std::size_t j = 0; j < n; ++j) {
          const double x = body.read(p.type, e.name);
          if (is_face && static_cast<int>(k) == list_prop &&
              !(x >= 0 && x < static_cast<double>(mesh.positions.size())))
            throw InputError(file, where(), fmt::format("vertex index {} out of range (the file has {} vertices)", x,
                                                        mesh.positions.size()));
          idx[j] = static_cast<std::uint32_t>(x);
        }
        if (is_face && static_cast<int>(k) == list_prop) {
          if (n < 3) throw InputError(file, where(), "a face needs at least 3 vertices");
          for (std::size_t j = 1; j + 1 < n; ++j) mesh.triangles.push_back({idx[0], idx[j], idx[j + 1]});
        }
      }
      if (is_vertex) {
        for (int c = 0; c < (have_normals ? 6 : 3); ++c)
          if (!std::isfinite(v[c]))
            throw InputError(file, fmt::format("element vertex #{}", i), "non-finite coordinate");
        mesh.positions.emplace_back(v[0], v[1], v[2]);
        if (have_normals) mesh.normals.emplace_back(v[3], v[4], v[5]);
      }
    }
  }
  if (mesh.triangles.empty() || mesh.positions.empty()) return TriMesh{};
  if (have_normals) {
    bool bad = false;
    for (auto& n : mesh.normals) {
      const float l = n.norm();
      if (!(l > 1e-12f)) { bad = true; break; }
      n /= l;
    }
    if (bad) compute_vertex_normals(mesh);
  } else {
    compute_vertex_normals(mesh);
  }
  return mesh;
}

TriMesh read_with_assimp(const fs::path& path) {
  const std::string file = path.string();
  Assimp::Importer importer;
  const aiScene* scene = importer.ReadFile(file, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices);
  if (!scene) throw InputError(file, "", std::string("cannot import mesh: ") + importer.GetErrorString());
  TriMesh mesh;
  for (unsigned mi = 0; mi < scene->mNumMeshes; ++mi) {
    const aiMesh* am = scene->mMeshes[mi];
    TriMesh part;
    for (unsigned i = 0; i < am->mNumVertices; ++i) {
      const aiVector3D& p = am->mVertices[i];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
        throw InputError(file, fmt::format("vertex {}", i), "non-finite coordinate");
      part.positions.emplace_back(p.x, p.y, p.z);
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines left over after triangulation
      for (unsigned j = 0; j < 3; ++j)
        if (face.mIndices[j] >= am->mNumVertices)
          throw InputError(file, fmt::format("face {}", f), "vertex index out of range");
      part.triangles.push_back({face.mIndices[0], face.mIndices[1], face.mIndices[2]});
    }
    compute_vertex_normals(part);
    mesh.append(part);
  }
  if (mesh.empty()) return TriMesh{};
  return mesh;
}

}  // namespace

TriMesh load_mesh(const fs::path& file) {
  if (!fs::exists(file)) throw InputError(file.string(), "", "mesh file does not exist");
  std::string ext = file.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".ply") return read_ply(file);
  if (ext == ".obj" || ext == ".stl") return read_with_assimp(file);
  throw InputError(file.string(), "", "unsupported mesh format (expected .ply, .obj or .stl)");
}

void write_ply(const fs::path& file, const TriMesh& m) {
  std::string out = fmt::format(
      "ply\nformat binary_little_endian 1.0\ncomment mpsfx\nelement vertex {}\nproperty float x\nproperty float y\n"
      "property float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face {}\n"
      "property list uchar int vertex_indices\nend_header\n",
      m.positions.size(), m.triangles.size());
  const std::size_t header = out.size();
  out.resize(header + m.positions.size() * 24 + m.triangles.size() * 13);
  char* p = out.data() + header;
  for (std::size_t i = 0; i < m.positions.size(); ++i) {
    const Eigen::Vector3f n = i < m.normals.size() ? m.normals[i] : Eigen::Vector3f::UnitY();
    const float v[6] = {m.positions[i].x(), m.positions[i].y(), m.positions[i].z(), n.x(), n.y(), n.z()};
    std::memcpy(p, v, 24);
    p += 24;
  }
  for (const auto& t : m.triangles) {
    *p++ = 3;
    const std::int32_t idx[3] = {static_cast<std::int32_t>(t[0]), static_cast<std::int32_t>(t[1]),
                                 static_cast<std::int32_t>(t[2])};
    std::memcpy(p, idx, 12);
    p += 12;
  }
  write_file_atomically(file, out);
}

TriMesh make_sphere(const Eigen::Vector3f& c, float r, int rings, int segments) {
  // Poles are single vertices and the seam is shared, so the mesh is closed exactly (no float-rounded copies).
  TriMesh m;
  const double pi = std::numbers::pi;
  auto add = [&](const Eigen::Vector3f& n) {
    m.positions.push_back(c + r * n);
    m.normals.push_back(n);
  };
  add(Eigen::Vector3f::UnitY());
  for (int i = 1; i < rings; ++i) {
    const double th = pi * i / rings;
    for (int j = 0; j < segments; ++j) {
      const double ph = 2.0 * pi * j / segments;
      add(Eigen::Vector3f(static_cast<float>(std::sin(th) * std::cos(ph)), static_cast<float>(std::cos(th)),
                          static_cast<float>(-std::sin(th) * std::sin(ph))));
    }
  }
  add(-Eigen::Vector3f::UnitY());
  const auto south = static_cast<std::uint32_t>(m.positions.size() - 1);
  auto ring = [&](int i, int j) { return static_cast<std::uint32_t>(1 + (i - 1) * segments + (j % segments)); };
  for (int j = 0; j < segments; ++j) {
    m.triangles.push_back({0, ring(1, j), ring(1, j + 1)});
    m.triangles.push_back({south, ring(rings - 1, j + 1), ring(rings - 1, j)});
  }
  for (int i = 1; i + 1 < rings; ++i)
    for (int j = 0; j < segments; ++j) {
      m.triangles.push_back({ring(i, j), ring(i + 1, j), ring(i, j + 1)});
      m.triangles.push_back({ring(i, j + 1), ring(i + 1, j), ring(i + 1, j + 1)});
    }
  return m;
}

TriMesh make_box(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  TriMesh m;
  for (int axis = 0; axis < 3; ++axis)
    for (int side = 0; side < 2; ++side) {
      const int u = (axis + 1) % 3, v = (axis + 2) % 3;
      Eigen::Vector3f n = Eigen::Vector3f::Zero();
      n[axis] = side ? 1.0f : -1.0f;
      const auto base = static_cast<std::uint32_t>(m.positions.size());
      for (int k = 0; k < 4; ++k) {
        Eigen::Vector3f p;
        p[axis] = side ? hi[axis] : lo[axis];
        p[u] = (k == 1 || k == 2) ? hi[u] : lo[u];
        p[v] = (k >= 2) ? hi[v] : lo[v];
        m.positions.push_back(p);
        m.normals.push_back(n);
      }
      // Counter-clockwise seen from outside: (u, v) is right-handed with the axis, so flip on the low side.
      if (side) {
        m.triangles.push_back({base, base + 1, base + 2});
        m.triangles.push_back({base, base + 2, base + 3});
      } else {
        m.triangles.push_back({base, base + 2, base + 1});
        m.triangles.push_back({base, base + 3, base + 2});
      }
    }
  return m;
}

TriMesh make_tank(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi, float t) {
  // One closed surface: the outer box without its top, the inner box without its top turned inside out, and the
  // rim joining them at y = hi.y. Faces carry flat normals pointing out of the glass.
  const Eigen::Vector3f olo = lo - Eigen::Vector3f(t, t, t), ohi(hi.x() + t, hi.y(), hi.z() + t);
  TriMesh m;
  // A planar quad a-b-c-d (in order around it) facing n: the winding is chosen to agree with n.
  auto quad = [&](const Eigen::Vector3f& a, const Eigen::Vector3f& b, const Eigen::Vector3f& c,
                  const Eigen::Vector3f& d, const Eigen::Vector3f& n) {
    const auto base = static_cast<std::uint32_t>(m.positions.size());
    for (const auto* p : {&a, &b, &c, &d}) {
      m.positions.push_back(*p);
      m.normals.push_back(n);
    }
    if ((b - a).cross(c - a).dot(n) >= 0.0f) {
      m.triangles.push_back({base, base + 1, base + 2});
      m.triangles.push_back({base, base + 2, base + 3});
    } else {
      m.triangles.push_back({base, base + 2, base + 1});
      m.triangles.push_back({base, base + 3, base + 2});
    }
  };
  auto open_box = [&](const Eigen::Vector3f& l, const Eigen::Vector3f& h, float sign) {
    const TriMesh b = make_box(l, h);
    for (std::size_t f = 0; f < 6; ++f) {
      const Eigen::Vector3f n = b.normals[4 * f];
      if (n.y() > 0.5f) continue;  // no top
      quad(b.positions[4 * f], b.positions[4 * f + 1], b.positions[4 * f + 2], b.positions[4 * f + 3], sign * n);
    }
  };
  open_box(olo, ohi, 1.0f);
  open_box(lo, hi, -1.0f);
  const float y = hi.y();
  const Eigen::Vector3f up = Eigen::Vector3f::UnitY();
  quad({olo.x(), y, olo.z()}, {ohi.x(), y, olo.z()}, {ohi.x(), y, lo.z()}, {olo.x(), y, lo.z()}, up);  // -z strip
  quad({olo.x(), y, hi.z()}, {ohi.x(), y, hi.z()}, {ohi.x(), y, ohi.z()}, {olo.x(), y, ohi.z()}, up);  // +z strip
  quad({olo.x(), y, lo.z()}, {lo.x(), y, lo.z()}, {lo.x(), y, hi.z()}, {olo.x(), y, hi.z()}, up);      // -x strip
  quad({hi.x(), y, lo.z()}, {ohi.x(), y, lo.z()}, {ohi.x(), y, hi.z()}, {hi.x(), y, hi.z()}, up);      // +x strip
  return m;
}

}  // namespace mpsfx::render
