// The cache manifest (DIR/cache/manifest.json), cache paths and the file digest. Frame files: cache.cpp.
//
// write_manifest checks the same invariants read_manifest enforces, so whatever is written can be read back:
// dimension 2 or 3, l0 and fps positive, per_material has one count per material and sums to total, frame
// indices strictly increase, frame files are plain relative names.
#include "sim/cache/cache.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>

#include "sim/util/atomic_file.h"
#include "sim/util/error.h"
#include "sim/util/params.h"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace mpsfx {
namespace {

constexpr const char* kFormatTag = "mpsfx-cache";
constexpr int kFormatVersion = 1;

fs::path manifest_path(const fs::path& out_dir) { return cache_dir(out_dir) / "manifest.json"; }

// A frame file must stay inside DIR/cache: a relative path without "..".
bool plain_relative(const std::string& s) {
  const fs::path p(s);
  if (s.empty() || p.is_absolute()) return false;
  for (const auto& part : p)
    if (part == "..") return false;
  return true;
}

void check_for_writing(const Manifest& m, const fs::path& file) {
  auto bad = [&](const std::string& field, const std::string& why) {
    throw std::invalid_argument(file.string() + ": " + field + ": " + why);
  };
  if (m.dimension != 2 && m.dimension != 3) bad("/dimension", "must be 2 or 3");
  if (!(m.l0 > 0.0) || !std::isfinite(m.l0)) bad("/l0", "must be a positive finite number");
  if (!(m.fps > 0.0) || !std::isfinite(m.fps)) bad("/fps", "must be a positive finite number");
  for (std::size_t i = 0; i < m.materials.size(); ++i)
    if (!(m.materials[i].density >= 0.0) || !std::isfinite(m.materials[i].density))
      bad(fmt::format("/materials/{}/density", i), "must be a finite number >= 0");
  for (std::size_t i = 0; i < m.frames.size(); ++i) {
    const FrameRecord& r = m.frames[i];
    const std::string at = fmt::format("/frames/{}", i);
    if (r.index < 0) bad(at + "/index", "must be >= 0");
    if (i > 0 && r.index <= m.frames[i - 1].index) bad(at + "/index", "frame indices must strictly increase");
    if (!std::isfinite(r.time)) bad(at + "/time", "must be finite");
    if (!plain_relative(r.file)) bad(at + "/file", "must be a relative path inside the cache folder");
    if (r.per_material.size() != m.materials.size())
      bad(at + "/per_material", fmt::format("has {} counts for {} materials", r.per_material.size(),
                                            m.materials.size()));
    std::size_t sum = 0;
    for (auto c : r.per_material) sum += c;
    if (sum != r.total) bad(at + "/total", fmt::format("is {} but per_material sums to {}", r.total, sum));
    if (r.total > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
      bad(at + "/total", "more than 2^31-1 particles in one frame");
  }
}

std::size_t count_at(const Params& p, const std::string& pointer, double x) {
  if (x != std::floor(x) || x < 0 || x > static_cast<double>(std::numeric_limits<std::int32_t>::max()))
    throw InputError(p.file(), pointer, fmt::format("expected a particle count (integer >= 0), got {}", x));
  return static_cast<std::size_t>(x);
}

}  // namespace

fs::path cache_dir(const fs::path& out_dir) { return out_dir / "cache"; }

std::string frame_file_name(int index) {
  if (index < 0) throw std::invalid_argument(fmt::format("frame index must be >= 0, got {}", index));
  return fmt::format("frame_{:04d}.vdb", index);
}

std::optional<int> frame_index_of(const std::string& file_name, std::string_view prefix, std::string_view ext) {
  if (file_name.size() < prefix.size() + ext.size() + 4 || file_name.compare(0, prefix.size(), prefix) != 0 ||
      file_name.compare(file_name.size() - ext.size(), ext.size(), ext) != 0)
    return std::nullopt;
  const std::string digits = file_name.substr(prefix.size(), file_name.size() - prefix.size() - ext.size());
  if (digits.size() > 9 ||
      !std::all_of(digits.begin(), digits.end(), [](unsigned char c) { return std::isdigit(c) != 0; }))
    return std::nullopt;
  return std::stoi(digits);
}

std::size_t remove_frame_files_after(const fs::path& dir, std::string_view prefix, std::string_view ext, int last) {
  std::error_code ec;
  std::vector<fs::path> doomed;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file(ec)) continue;
    const auto k = frame_index_of(e.path().filename().string(), prefix, ext);
    if (k && *k > last) doomed.push_back(e.path());
  }
  std::size_t n = 0;
  for (const auto& p : doomed) n += fs::remove(p, ec) ? 1 : 0;
  return n;
}

void write_manifest(const fs::path& out_dir, const Manifest& m) {
  const fs::path file = manifest_path(out_dir);
  check_for_writing(m, file);
  json j;
  j["format"] = kFormatTag;
  j["version"] = kFormatVersion;
  j["scene_name"] = m.scene_name;
  j["scene_file"] = m.scene_file;
  j["scene_hash"] = m.scene_hash;
  j["dimension"] = m.dimension;
  j["l0"] = m.l0;
  j["fps"] = m.fps;
  j["units"] = m.units;
  json mats = json::array();
  for (const auto& mat : m.materials) mats.push_back({{"name", mat.name}, {"kind", mat.kind}, {"density", mat.density}});
  j["materials"] = std::move(mats);
  json frames = json::array();
  for (const auto& r : m.frames)
    frames.push_back({{"index", r.index}, {"time", r.time}, {"file", r.file}, {"per_material", r.per_material},
                      {"total", r.total}});
  j["frames"] = std::move(frames);
  j["scene"] = m.scene;
  j["extra"] = m.extra;
  ensure_writable_dir(cache_dir(out_dir));
  // nlohmann-json prints doubles with the shortest representation that parses back to the same value.
  write_file_atomically(file, j.dump(2) + "\n");
}

Manifest read_manifest(const fs::path& out_dir) {
  const fs::path path = manifest_path(out_dir);
  const std::string file = path.string();
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(file, "", "missing: no particle cache here (run `mpsfx simulate` first)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(file, "", "cannot open for reading");
  std::stringstream ss;
  ss << in.rdbuf();
  json j = parse_json_text(ss.str(), file);
  if (!j.is_object()) throw InputError(file, "/", "a manifest holds one JSON object");
  const Params p = Params::from_json(std::move(j), file);

  if (p.string("format") != kFormatTag)
    p.fail("format", fmt::format("expected \"{}\" (not an mpsfx cache manifest)", kFormatTag));
  const int version = p.integer("version");
  if (version != kFormatVersion)
    p.fail("version", fmt::format("cache format version {} is not supported (this build reads {})", version,
                                  kFormatVersion));
  Manifest m;
  m.scene_name = p.string("scene_name");
  m.scene_file = p.string("scene_file");
  m.scene_hash = p.string("scene_hash");
  m.dimension = p.integer("dimension", Range::closed(2, 3));
  m.l0 = p.number("l0", Range::positive());
  m.fps = p.number("fps", Range::positive());
  m.units = p.string("units");
  for (const Params& q : p.objects("materials")) {
    MaterialInfo mat;
    mat.name = q.string("name");
    mat.kind = q.string("kind");
    mat.density = q.number("density", Range::non_negative());
    q.finish();
    m.materials.push_back(std::move(mat));
  }
  if (!p.has("materials")) p.fail("materials", "required array is missing");
  if (!p.has("frames")) p.fail("frames", "required array is missing");
  for (const Params& q : p.objects("frames")) {
    FrameRecord r;
    r.index = q.integer("index", Range::non_negative());
    r.time = q.number("time");
    r.file = q.string("file");
    if (!plain_relative(r.file)) q.fail("file", "must be a relative path inside the cache folder");
    const auto counts = q.numbers("per_material", 0, Range::non_negative());
    if (counts.size() != m.materials.size())
      q.fail("per_material", fmt::format("has {} counts for {} materials", counts.size(), m.materials.size()));
    std::size_t sum = 0;
    for (std::size_t k = 0; k < counts.size(); ++k) {
      r.per_material.push_back(count_at(q, q.path_of("per_material") + "/" + std::to_string(k), counts[k]));
      sum += r.per_material.back();
    }
    r.total = static_cast<std::size_t>(q.integer("total", Range::non_negative()));
    if (sum != r.total) q.fail("total", fmt::format("is {} but per_material sums to {}", r.total, sum));
    if (!m.frames.empty() && r.index <= m.frames.back().index)
      q.fail("index", fmt::format("frame indices must strictly increase (previous {}, this {})",
                                  m.frames.back().index, r.index));
    q.finish();
    m.frames.push_back(std::move(r));
  }
  if (!p.has("scene")) p.fail("scene", "required key is missing");
  if (!p.has("extra")) p.fail("extra", "required key is missing");
  p.skip("scene");
  p.skip("extra");
  m.scene = p.raw().at("scene");
  m.extra = p.raw().at("extra");
  p.finish();
  return m;
}

std::string hash_file(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string(), "", "cannot open for hashing");
  // FNV-1a, 64 bit (offset basis and prime from the published FNV parameters).
  std::uint64_t h = 0xcbf29ce484222325ull;
  std::vector<char> buf(1 << 20);
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize got = in.gcount();
    for (std::streamsize i = 0; i < got; ++i) {
      h ^= static_cast<unsigned char>(buf[static_cast<std::size_t>(i)]);
      h *= 0x100000001b3ull;
    }
  }
  if (in.bad()) throw InputError(file.string(), "", "read error while hashing");
  return fmt::format("{:016x}", h);
}

}  // namespace mpsfx
