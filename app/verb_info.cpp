// mpsfx info DIR [--json] [--verify] [--threads N]: what a particle cache holds, from its manifest and the frame
// files' metadata.
#include <cstdio>
#include <iostream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "app/cli_common.h"
#include "sim/cache/cache.h"
#include "sim/util/error.h"

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace mpsfx::cli {
namespace {

// Everything `info` reports, gathered once and printed as text or JSON.
json summarize(const fs::path& out_dir, bool verify) {
  const Manifest m = read_manifest(out_dir);
  const fs::path cdir = cache_dir(out_dir);
  json j;
  j["cache_dir"] = cdir.string();
  j["scene_name"] = m.scene_name;
  j["scene_file"] = m.scene_file;
  j["scene_hash"] = m.scene_hash;
  j["dimension"] = m.dimension;
  j["l0"] = m.l0;
  j["fps"] = m.fps;
  j["units"] = m.units;
  // How the run that wrote the cache ended: complete, diverged (with the diagnosis), or still "running", which a
  // run that was stopped leaves (caches from before the status was kept have none: unknown).
  const auto st = m.extra.find("status");
  j["status"] = st != m.extra.end() && st->is_string() ? st->get<std::string>() : std::string("unknown");
  if (const auto d = m.extra.find("diagnosis"); d != m.extra.end() && d->is_string()) j["diagnosis"] = *d;

  std::uintmax_t bytes = 0;
  std::size_t particles = 0;
  for (const auto& f : m.frames) {
    const fs::path file = cdir / f.file;
    std::error_code ec;
    const auto size = fs::file_size(file, ec);
    if (ec) throw InputError(file.string(), "", "listed in the manifest but unreadable: " + ec.message());
    bytes += size;
    particles += f.total;
  }
  json frames = {{"count", m.frames.size()}};
  json scalars = json::array();
  if (!m.frames.empty()) {
    const FrameRecord &first = m.frames.front(), &last = m.frames.back();
    frames["first"] = first.index;
    frames["last"] = last.index;
    frames["time_first"] = first.time;
    frames["time_last"] = last.time;
    // Every frame file must agree with the manifest (its header: cheap); the first one also names the extra
    // attributes. --verify reads every frame's particle data too, which a file cut short after its header fails.
    for (const FrameRecord& r : m.frames) {
      const fs::path file = cdir / r.file;
      const FrameHeader h = check_frame_header(file, r);
      if (&r == &first)
        for (const auto& s : h.scalars) scalars.push_back(s);
      if (verify) {
        const ParticleFrame data = read_frame(file);
        if (data.size() != r.total)
          throw InputError(file.string(), "", "its particle data do not hold the particles its header lists");
        std::vector<std::size_t> per(m.materials.size(), 0);
        for (const auto mat : data.material) {
          if (mat >= per.size())
            throw InputError(file.string(), "", fmt::format("a particle has material {}; the manifest lists {} materials",
                                                            mat, per.size()));
          ++per[mat];
        }
        if (per != r.per_material)
          throw InputError(file.string(), "", "its particles per material differ from the manifest's counts");
      }
    }
  }
  j["frames"] = frames;
  json mats = json::array();
  for (std::size_t k = 0; k < m.materials.size(); ++k) {
    json mat = {{"name", m.materials[k].name}, {"kind", m.materials[k].kind}, {"density", m.materials[k].density}};
    if (!m.frames.empty()) {
      mat["particles_first"] = m.frames.front().per_material[k];
      mat["particles_last"] = m.frames.back().per_material[k];
    }
    mats.push_back(mat);
  }
  j["materials"] = mats;
  if (!m.frames.empty())
    j["particles"] = {{"first", m.frames.front().total}, {"last", m.frames.back().total}};
  j["attributes"] = {{"standard", {"P", "v", "pressure", "n", "material", "type", "id"}}, {"scalars", scalars}};
  j["files"] = {{"frame_files", m.frames.size()},
                {"bytes", bytes},
                {"megabytes", static_cast<double>(bytes) / 1e6},
                {"bytes_per_particle", particles ? json(static_cast<double>(bytes) / particles) : json(nullptr)}};
  return j;
}

std::string join(const json& a, const char* sep) {
  std::string out;
  for (const auto& e : a) out += (out.empty() ? "" : sep) + e.get<std::string>();
  return out;
}

void print_text(const json& j) {
  std::string s;
  s += fmt::format("cache       {}\n", j["cache_dir"].get<std::string>());
  s += fmt::format("scene       {} ({}, hash {})\n", j["scene_name"].get<std::string>(),
                   j["scene_file"].get<std::string>(), j["scene_hash"].get<std::string>());
  s += fmt::format("dimension   {}D, l0 = {:.6g} m, {:.6g} fps, units {}\n", j["dimension"].get<int>(), j["l0"].get<double>(),
                   j["fps"].get<double>(), j["units"].get<std::string>());
  const std::string status = j["status"].get<std::string>();
  if (status == "running")
    s += "status      incomplete: the run that wrote it did not finish (stopped, or still running)\n";
  else if (status == "diverged")
    s += fmt::format("status      diverged: {}\n", j.value("diagnosis", std::string("(no diagnosis)")));
  else
    s += fmt::format("status      {}\n", status);
  const json& fr = j["frames"];
  if (fr["count"].get<std::size_t>() == 0) {
    s += "frames      0\n";
  } else {
    s += fmt::format("frames      {} (indices {}..{}), t = {:.6g} .. {:.6g} s\n", fr["count"].get<std::size_t>(),
                     fr["first"].get<int>(), fr["last"].get<int>(), fr["time_first"].get<double>(),
                     fr["time_last"].get<double>());
    s += fmt::format("particles   {} in the first frame, {} in the last\n", j["particles"]["first"].get<std::size_t>(),
                     j["particles"]["last"].get<std::size_t>());
  }
  bool head = true;
  for (const auto& mat : j["materials"]) {
    s += fmt::format("{}{} ({}, {:.6g} kg/m3)", head ? "materials   " : "            ", mat["name"].get<std::string>(),
                     mat["kind"].get<std::string>(), mat["density"].get<double>());
    if (mat.contains("particles_first"))
      s += fmt::format(": {} -> {} particles", mat["particles_first"].get<std::size_t>(),
                       mat["particles_last"].get<std::size_t>());
    s += "\n";
    head = false;
  }
  const json& sc = j["attributes"]["scalars"];
  s += fmt::format("attributes  {}{}{}\n", join(j["attributes"]["standard"], " "), sc.empty() ? "" : " + ",
                   join(sc, " "));
  const json& fi = j["files"];
  s += fmt::format("files       {} frame files, {:.2f} MB", fi["frame_files"].get<std::size_t>(),
                   fi["megabytes"].get<double>());
  if (!fi["bytes_per_particle"].is_null())
    s += fmt::format(", {:.1f} bytes per particle", fi["bytes_per_particle"].get<double>());
  s += "\n";
  std::fputs(s.c_str(), stdout);
}

}  // namespace

void add_info(CLI::App& app, int& exit_code) {
  auto* cmd = app.add_subcommand("info", "summarize a particle cache: scene, frames, particle counts, file sizes");
  struct Options {
    std::string dir;
    bool as_json = false, verify = false;
    int threads = 0;
  };
  auto opt = std::make_shared<Options>();
  cmd->add_option("DIR", opt->dir, "output directory of a simulation (holds cache/manifest.json)")->required()
      ->check(non_empty_path());
  cmd->add_flag("--json", opt->as_json, "print the summary as JSON");
  cmd->add_flag("--verify", opt->verify, "read every frame's particle data, not only each file's header");
  add_threads_option(*cmd, opt->threads);  // --verify decompresses frames in parallel
  cmd->callback([opt, &exit_code] {
    const auto limit = limit_threads(opt->threads);
    const json j = summarize(opt->dir, opt->verify);
    if (opt->as_json) std::cout << j.dump(2) << "\n";
    else print_text(j);
    std::cout.flush();
    exit_code = 0;
  });
}

}  // namespace mpsfx::cli
