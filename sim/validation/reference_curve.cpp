#include "sim/validation/reference_curve.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "sim/util/error.h"

namespace mpsfx::validation {

Curve read_curve(const std::filesystem::path& csv, int tcol, int vcol, const std::string& quantity) {
  std::ifstream in(csv);
  if (!in) throw InputError(csv.string(), "", "cannot open reference data");
  Curve c;
  std::string line;
  bool header = true;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    if (header) { header = false; continue; }
    std::vector<std::string> cols;
    std::stringstream ss(line);
    for (std::string f; std::getline(ss, f, ',');) cols.push_back(f);
    if (!quantity.empty() && (cols.empty() || cols[0] != quantity)) continue;
    if (cols.size() <= static_cast<std::size_t>(std::max(tcol, vcol)) || cols[vcol].empty()) continue;
    try {
      c.t.push_back(std::stod(cols[tcol]));
      c.v.push_back(std::stod(cols[vcol]));
    } catch (const std::exception&) {
      throw InputError(csv.string(), "line " + std::to_string(lineno), "not a number");
    }
  }
  if (c.t.empty()) throw InputError(csv.string(), quantity, "no data rows");
  return c;
}

double interpolate(const std::vector<double>& t, const std::vector<double>& v, double x) {
  if (t.empty()) return NAN;
  if (x <= t.front()) return v.front();
  for (std::size_t i = 1; i < t.size(); ++i)
    if (x <= t[i]) return v[i - 1] + (v[i] - v[i - 1]) * (x - t[i - 1]) / (t[i] - t[i - 1]);
  return v.back();
}

double rms_against(const Curve& ref, const std::vector<double>& ts, const std::vector<double>& vs,
                   double time_scale) {
  double se = 0.0;
  for (std::size_t k = 0; k < ref.size(); ++k) {
    const double d = interpolate(ts, vs, ref.t[k] / time_scale) - ref.v[k];
    se += d * d;
  }
  return std::sqrt(se / static_cast<double>(ref.size()));
}

std::filesystem::path default_refs_dir() {
  if (const char* e = std::getenv("MPSFX_REFS")) return e;
#ifdef MPSFX_SOURCE_DIR
  return std::filesystem::path(MPSFX_SOURCE_DIR) / ".." / "shared" / "refs";
#else
  return std::filesystem::path("..") / "shared" / "refs";
#endif
}

}  // namespace mpsfx::validation
