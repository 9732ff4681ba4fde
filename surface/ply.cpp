#include "surface/ply.h"

#include <bit>
#include <cstring>
#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "sim/util/atomic_file.h"
#include "sim/util/error.h"

namespace mpsfx::surface {

static_assert(std::endian::native == std::endian::little, "the PLY writer stores native little-endian data");

void write_ply(const std::filesystem::path& file, const TriangleMesh& mesh, const std::vector<std::string>& comments) {
  const TriangleMesh* m = &mesh;
  TriangleMesh with_normals;
  if (mesh.normals.size() != mesh.positions.size()) {
    with_normals = mesh;
    with_normals.compute_vertex_normals();
    m = &with_normals;
  }
  std::string header = "ply\nformat binary_little_endian 1.0\n";
  for (const auto& c : comments) {
    std::string line = c;
    for (char& ch : line)
      if (ch == '\n' || ch == '\r') ch = ' ';
    header += "comment " + line + "\n";
  }
  header += fmt::format(
      "element vertex {}\nproperty float x\nproperty float y\nproperty float z\n"
      "property float nx\nproperty float ny\nproperty float nz\n"
      "element face {}\nproperty list uchar int vertex_indices\nend_header\n",
      m->positions.size(), m->triangles.size());

  write_atomically(file, [&](const std::filesystem::path& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(tmp.string(), "", "cannot open for writing");
    out.write(header.data(), static_cast<std::streamsize>(header.size()));
    std::vector<float> vbuf;
    vbuf.reserve(6 * m->positions.size());
    for (std::size_t i = 0; i < m->positions.size(); ++i) {
      for (int k = 0; k < 3; ++k) vbuf.push_back(m->positions[i][k]);
      for (int k = 0; k < 3; ++k) vbuf.push_back(m->normals[i][k]);
    }
    out.write(reinterpret_cast<const char*>(vbuf.data()), static_cast<std::streamsize>(vbuf.size() * sizeof(float)));
    std::vector<char> fbuf(m->triangles.size() * 13);
    char* p = fbuf.data();
    for (const auto& t : m->triangles) {
      *p++ = 3;
      for (int k = 0; k < 3; ++k) {
        const std::int32_t v = static_cast<std::int32_t>(t[k]);
        std::memcpy(p, &v, 4);
        p += 4;
      }
    }
    out.write(fbuf.data(), static_cast<std::streamsize>(fbuf.size()));
    out.flush();
    if (!out) throw InputError(tmp.string(), "", "write failed (disk full?)");
  });
}

namespace {

enum class Type { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

bool parse_type(const std::string& s, Type& t) {
  static const std::pair<const char*, Type> names[] = {
      {"char", Type::Int8},     {"int8", Type::Int8},     {"uchar", Type::UInt8},    {"uint8", Type::UInt8},
      {"short", Type::Int16},   {"int16", Type::Int16},   {"ushort", Type::UInt16},  {"uint16", Type::UInt16},
      {"int", Type::Int32},     {"int32", Type::Int32},   {"uint", Type::UInt32},    {"uint32", Type::UInt32},
      {"float", Type::Float32}, {"float32", Type::Float32}, {"double", Type::Float64}, {"float64", Type::Float64}};
  for (const auto& [n, ty] : names)
    if (s == n) { t = ty; return true; }
  return false;
}

std::size_t type_size(Type t) {
  switch (t) {
    case Type::Int8: case Type::UInt8: return 1;
    case Type::Int16: case Type::UInt16: return 2;
    case Type::Int32: case Type::UInt32: case Type::Float32: return 4;
    case Type::Float64: return 8;
  }
  return 0;
}

struct Property {
  std::string name;
  Type type = Type::Float32;
  bool is_list = false;
  Type count_type = Type::UInt8;
};

struct Element {
  std::string name;
  std::size_t count = 0;
  std::vector<Property> props;
};

// Reads one value of type t from a binary stream (little-endian) or an ascii token stream.
class Source {
public:
  Source(std::istream& in, bool ascii, const std::string& file) : in_(in), ascii_(ascii), file_(file) {}
  double read(Type t) {
    if (ascii_) {
      double v;
      if (!(in_ >> v)) fail();
      return v;
    }
    unsigned char b[8];
    const std::size_t n = type_size(t);
    if (!in_.read(reinterpret_cast<char*>(b), static_cast<std::streamsize>(n))) fail();
    switch (t) {
      case Type::Int8: return static_cast<std::int8_t>(b[0]);
      case Type::UInt8: return b[0];
      case Type::Int16: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
      case Type::UInt16: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
      case Type::Int32: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
      case Type::UInt32: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
      case Type::Float32: { float v; std::memcpy(&v, b, 4); return v; }
      case Type::Float64: { double v; std::memcpy(&v, b, 8); return v; }
    }
    return 0;
  }

private:
  [[noreturn]] void fail() { throw InputError(file_, "", "truncated PLY data (file ends before the declared elements)"); }
  std::istream& in_;
  bool ascii_;
  const std::string& file_;
};

}  // namespace

PlyFile read_ply(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(file, "", "cannot open PLY file");
  auto bad = [&](const std::string& why) { return InputError(file, "header", why); };

  std::string line;
  if (!std::getline(in, line) || (line != "ply" && line != "ply\r")) throw bad("not a PLY file (no 'ply' magic)");
  PlyFile out;
  std::vector<Element> elements;
  bool ascii = false, have_format = false;
  while (true) {
    if (!std::getline(in, line)) throw bad("header has no end_header");
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    if (word == "end_header") break;
    if (word == "format") {
      std::string fmt_name, version;
      ls >> fmt_name >> version;
      if (fmt_name == "ascii") ascii = true;
      else if (fmt_name != "binary_little_endian") throw bad("unsupported PLY format '" + fmt_name + "'");
      have_format = true;
    } else if (word == "comment" || word == "obj_info") {
      std::string rest;
      std::getline(ls, rest);
      if (!rest.empty() && rest.front() == ' ') rest.erase(0, 1);
      if (word == "comment") out.comments.push_back(rest);
    } else if (word == "element") {
      Element e;
      long long count = -1;
      ls >> e.name >> count;
      if (e.name.empty() || count < 0) throw bad("malformed element line '" + line + "'");
      e.count = static_cast<std::size_t>(count);
      elements.push_back(e);
    } else if (word == "property") {
      if (elements.empty()) throw bad("property before any element");
      Property p;
      std::string t;
      ls >> t;
      if (t == "list") {
        std::string ct, vt;
        ls >> ct >> vt >> p.name;
        if (!parse_type(ct, p.count_type) || !parse_type(vt, p.type)) throw bad("unknown list type in '" + line + "'");
        p.is_list = true;
      } else {
        ls >> p.name;
        if (!parse_type(t, p.type)) throw bad("unknown property type '" + t + "'");
      }
      elements.back().props.push_back(p);
    } else if (!word.empty()) {
      throw bad("unknown header line '" + line + "'");
    }
  }
  if (!have_format) throw bad("no format line");

  Source src(in, ascii, file);
  bool have_vertices = false;
  for (const Element& e : elements) {
    if (e.name == "vertex") {
      have_vertices = true;
      int ix[6] = {-1, -1, -1, -1, -1, -1};
      const char* names[6] = {"x", "y", "z", "nx", "ny", "nz"};
      for (std::size_t i = 0; i < e.props.size(); ++i)
        for (int k = 0; k < 6; ++k)
          if (e.props[i].name == names[k] && !e.props[i].is_list) ix[k] = static_cast<int>(i);
      if (ix[0] < 0 || ix[1] < 0 || ix[2] < 0) throw bad("vertex element lacks x, y or z");
      const bool normals = ix[3] >= 0 && ix[4] >= 0 && ix[5] >= 0;
      out.mesh.positions.resize(e.count);
      if (normals) out.mesh.normals.resize(e.count);
      std::vector<double> vals(e.props.size());
      for (std::size_t v = 0; v < e.count; ++v) {
        for (std::size_t i = 0; i < e.props.size(); ++i) {
          if (e.props[i].is_list) {
            const auto n = static_cast<std::size_t>(src.read(e.props[i].count_type));
            for (std::size_t j = 0; j < n; ++j) src.read(e.props[i].type);
            vals[i] = 0;
          } else {
            vals[i] = src.read(e.props[i].type);
          }
        }
        out.mesh.positions[v] = Eigen::Vector3f(float(vals[ix[0]]), float(vals[ix[1]]), float(vals[ix[2]]));
        if (normals) out.mesh.normals[v] = Eigen::Vector3f(float(vals[ix[3]]), float(vals[ix[4]]), float(vals[ix[5]]));
      }
    } else if (e.name == "face") {
      int list = -1;
      for (std::size_t i = 0; i < e.props.size(); ++i)
        if (e.props[i].is_list && (e.props[i].name == "vertex_indices" || e.props[i].name == "vertex_index"))
          list = static_cast<int>(i);
      if (list < 0) throw bad("face element lacks a vertex_indices list");
      out.mesh.triangles.reserve(e.count);
      for (std::size_t f = 0; f < e.count; ++f) {
        for (std::size_t i = 0; i < e.props.size(); ++i) {
          const Property& p = e.props[i];
          if (!p.is_list) { src.read(p.type); continue; }
          const double n = src.read(p.count_type);
          if (static_cast<int>(i) != list) {
            for (int j = 0; j < static_cast<int>(n); ++j) src.read(p.type);
            continue;
          }
          if (n != 3) throw InputError(file, fmt::format("face {}", f), fmt::format("has {} vertices; only triangles are read", n));
          std::array<std::uint32_t, 3> t{};
          for (int k = 0; k < 3; ++k) {
            const double idx = src.read(p.type);
            if (idx < 0 || idx >= static_cast<double>(out.mesh.positions.size()))
              throw InputError(file, fmt::format("face {}", f), fmt::format("vertex index {} out of range", idx));
            t[k] = static_cast<std::uint32_t>(idx);
          }
          out.mesh.triangles.push_back(t);
        }
      }
    } else {
      // Unknown element: skip its records.
      for (std::size_t r = 0; r < e.count; ++r)
        for (const Property& p : e.props) {
          if (p.is_list) {
            const auto n = static_cast<std::size_t>(src.read(p.count_type));
            for (std::size_t j = 0; j < n; ++j) src.read(p.type);
          } else {
            src.read(p.type);
          }
        }
    }
  }
  if (!have_vertices) throw bad("no vertex element");
  return out;
}

}  // namespace mpsfx::surface
