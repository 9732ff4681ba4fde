#pragma once
// Pieces the `mpsfx study` sweeps share: the Pareto front of (cost, error) and drawing the gnuplot chart.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "sim/util/atomic_file.h"

namespace mpsfx::cli {

// Flags the non-dominated rows among those `in` accepts: no other accepted row is at least as cheap and as
// accurate, and better in one of the two.
template <class Row, class In, class Cost, class Metric, class Flag>
void mark_pareto(std::vector<Row>& rows, In in, Cost cost, Metric metric, Flag flag) {
  for (auto& r : rows) {
    if (!in(r)) continue;
    flag(r) = true;
    for (const auto& o : rows) {
      if (&o == &r || !in(o)) continue;
      const bool no_worse = cost(o) <= cost(r) && metric(o) <= metric(r);
      const bool better = cost(o) < cost(r) || metric(o) < metric(r);
      if (no_worse && better) {
        flag(r) = false;
        break;
      }
    }
  }
}

// Writes out/<name> (a gnuplot script) atomically and runs gnuplot in `out`; a missing gnuplot only warns.
inline void draw_chart(const std::filesystem::path& out, const std::string& name, const std::string& script) {
  write_file_atomically(out / name, script);
  const std::string cmd = fmt::format("cd '{}' && gnuplot {} 2>&1", out.string(), name);
  if (std::system(cmd.c_str()) != 0)
    std::fprintf(stderr, "study: gnuplot failed or is missing; CSV written, chart not drawn\n");
}

}  // namespace mpsfx::cli
