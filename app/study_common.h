#pragma once
// Pieces the `mpsfx study` sweeps share: the Pareto front of (cost, error) and drawing the gnuplot chart.
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <unistd.h>

#include <fmt/format.h>

#include "app/cli_common.h"
#include "sim/util/atomic_file.h"
#include "sim/util/error.h"

namespace mpsfx::cli {

// The options every study takes: the base scene, the output folder, a machine label for the chart, a quick
// subset, redrawing from a stored CSV, and --threads.
struct StudyOptions {
  std::string scene, out = "docs/study", machine, replot;
  bool quick = false;
  int threads = 0;
};

// Text from the user (a scene's name, --machine) inside a gnuplot script. gnuplot runs what stands between
// backquotes in a double-quoted string as a shell command, and a quote would end the string: gp_text makes text
// safe in a double-quoted title (backquotes and double quotes become single quotes, backslashes slashes, line breaks
// spaces); gp_file quotes a file name as a single-quoted string, in which gnuplot substitutes nothing (a quote in it
// doubled, as gnuplot reads it). An audit ran `touch` through a scene named x;touch INJ2; and a -o with a quote.
inline std::string gp_text(std::string s) {
  for (char& c : s) {
    if (c == '`' || c == '"') c = '\'';
    else if (c == '\\') c = '/';
    else if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = ' ';
  }
  return s;
}
inline std::string gp_file(const std::string& name) {
  std::string q = "'";
  for (char c : name) {
    // gnuplot ends an unterminated string at the line's end and reads the rest as the next command line.
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f)
      throw InputError(name, "", "a file name for the chart holds a control character");
    q += c;
    if (c == '\'') q += '\'';
  }
  return q + "'";
}

// " (machine)" for a chart title, or nothing when no --machine was given.
inline std::string machine_suffix(const std::string& machine) {
  return machine.empty() ? std::string() : " (" + gp_text(machine) + ")";
}

inline void add_study_options(CLI::App& cmd, StudyOptions& o, const std::string& scene_help,
                              const std::string& quick_help) {
  cmd.add_option("--scene", o.scene, scene_help)->check(non_empty_path());
  cmd.add_option("-o,--out", o.out, "output folder for CSV, data and chart")->check(non_empty_path());
  cmd.add_option("--machine", o.machine, "machine description printed on the chart");
  cmd.add_flag("--quick", o.quick, quick_help);
  cmd.add_option("--replot", o.replot, "redraw the chart from a CSV this study wrote, without running")
      ->check(non_empty_path())
      ->excludes(cmd.get_option("--quick"));  // a replot runs nothing: --quick would be silently ignored
  add_threads_option(cmd, o.threads);
}

// A row of a study CSV: the quoted label (first column, no commas inside) and the columns after it, unquoted.
// number(k) and whole(k) read column k after the label; a field that is not one (the study writes "nan" for a
// diverged run's errors, which number() accepts) is an error naming the file, line and column.
struct StudyCsvRow {
  std::string file;
  int line = 0;
  std::string label;
  std::vector<std::string> fields;
  double number(std::size_t k) const {
    const std::string& s = fields.at(k);
    const std::optional<double> x = parse_number(s);
    if (!x) throw InputError(file, fmt::format("line {}, column {}", line, k + 2), "expected a number, got \"" + s + "\"");
    return *x;
  }
  unsigned long whole(std::size_t k) const {
    const std::string& s = fields.at(k);
    unsigned long x = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
    if (s.empty() || ec != std::errc() || end != s.data() + s.size())
      throw InputError(file, fmt::format("line {}, column {}", line, k + 2),
                       "expected a whole number, got \"" + s + "\"");
    return x;
  }
};

// Reads a CSV a study wrote (for --replot): the first line must equal `header` (the study's own, without its
// newline), then at least one row with at least `min_fields` columns after the label. Errors name the file and
// the line.
inline std::vector<StudyCsvRow> read_study_csv(const std::filesystem::path& file, std::size_t min_fields,
                                               std::string header) {
  if (!header.empty() && header.back() == '\n') header.pop_back();
  std::ifstream in(file);
  if (!in) throw InputError(file.string(), "", "cannot open study CSV");
  std::string line;
  // A CSV that went through Windows or a spreadsheet ends its lines in \r\n.
  auto next_line = [&](std::string& l) {
    if (!std::getline(in, l)) return false;
    if (!l.empty() && l.back() == '\r') l.pop_back();
    return true;
  };
  next_line(line);
  if (line != header)
    throw InputError(file.string(), "line 1", "not the CSV of this study (its header is \"" + header + "\")");
  std::vector<StudyCsvRow> rows;
  for (int n = 2; next_line(line); ++n) {
    if (line.empty()) continue;
    StudyCsvRow r;
    r.file = file.string();
    r.line = n;
    std::stringstream ss(line);
    bool first = true;
    for (std::string x; std::getline(ss, x, ',');) {
      if (x.size() >= 2 && x.front() == '"' && x.back() == '"') x = x.substr(1, x.size() - 2);
      if (first) r.label = x;
      else r.fields.push_back(x);
      first = false;
    }
    if (r.fields.size() < min_fields)
      throw InputError(file.string(), fmt::format("line {}", n), "row has too few columns");
    rows.push_back(std::move(r));
  }
  if (rows.empty()) throw InputError(file.string(), "", "no rows to plot");
  return rows;
}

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

// Runs `gnuplot SCRIPT` in the folder `dir`, without a shell (the folder and the script's name are arguments, never
// parsed as a command line), and returns whether it succeeded; what gnuplot printed goes to `said`.
bool run_gnuplot(const std::filesystem::path& dir, const std::string& script, std::string& said);

// Writes out/<name> (a gnuplot script) atomically and runs gnuplot in `out`; a missing gnuplot only warns, and so
// does a failing one (the chart is then not claimed: returns false). gnuplot's own output (warnings such as an
// empty range for a constant series) is shown only if it fails: a quiet run stays quiet.
// The chart is written atomically too: the script, named X.gp, must set its output to X.png (every chart's does; a
// script that does not is a programming error, std::logic_error). It is run as a copy that draws X.png.tmp.<pid>,
// renamed to X.png once gnuplot succeeds. A failing gnuplot had left the panels it drew in X.png (the count model's
// oscillation chart, 2026-12-24); the last good chart is kept instead.
inline bool draw_chart(const std::filesystem::path& out, const std::string& name, const std::string& script) {
  namespace fs = std::filesystem;
  if (name.size() <= 3 || name.compare(name.size() - 3, 3, ".gp") != 0)
    throw std::logic_error("draw_chart: the script's name must end in .gp: " + name);
  const std::string png = name.substr(0, name.size() - 3) + ".png", line = "set output " + gp_file(png) + "\n";
  const auto at = script.find(line);
  if (at == std::string::npos) throw std::logic_error("draw_chart: " + name + " does not set its output to " + png);
  write_file_atomically(out / name, script);
  const std::string suffix = ".tmp." + std::to_string(::getpid()), tmp = png + suffix, run = name + suffix;
  std::string copy = script;
  copy.replace(at, line.size(), "set output " + gp_file(tmp) + "\n");
  write_file_atomically(out / run, copy);
  std::string said;
  bool ok = run_gnuplot(out, run, said);
  std::error_code ec;
  fs::remove(out / run, ec);
  if (ok) {
    fs::rename(out / tmp, out / png, ec);
    if (ec) {
      said = "cannot move " + tmp + " to " + png + ": " + ec.message() + "\n";
      ok = false;
    }
  }
  if (!ok) fs::remove(out / tmp, ec);
  if (ok) return true;
  std::fprintf(stderr, "warning: gnuplot failed or is missing: %s not drawn (its data are written)%s%s",
               name.c_str(), said.empty() ? "" : ":\n", said.empty() ? "\n" : said.c_str());
  return false;
}

// DIR/bubble_metrics.png from DIR/bubble_metrics.csv (written by the simulation of a scene with a "bubble"
// block), if that exists: the bubble's height and size, its clusters, its shape and the gas left, per frame, with
// the burst time marked. Called by `mpsfx simulate` and `mpsfx run`, also after a divergence.
inline void plot_bubble_metrics(const std::filesystem::path& dir) {
  const std::filesystem::path csv = dir / "bubble_metrics.csv";
  if (!std::filesystem::exists(csv)) return;
  // The burst time: the last column of the last row, empty until a burst happened.
  std::string burst;
  {
    std::ifstream in(csv);
    for (std::string line; std::getline(in, line);)
      if (!line.empty()) burst = line.substr(line.rfind(',') + 1);
  }
  std::string gp =
      "set terminal pngcairo size 1200,900 font ',10' noenhanced\n"
      "set output 'bubble_metrics.png'\n"
      "set datafile separator ','\n"
      "set key autotitle columnhead top left\nset grid\nset xlabel 't [s]'\n";
  // The burst time as a number (the CSV is a file in DIR: whatever else stands there is not pasted into the script).
  if (const std::optional<double> t = parse_number(burst); t && std::isfinite(*t))
    gp += fmt::format("set arrow 1 from {0:.9g}, graph 0 to {0:.9g}, graph 1 nohead dt 2 lw 2 lc 'red'\n", *t);
  gp +=
      "set multiplot layout 2,2 title 'bubble per frame (red dashes: first burst)'\n"
      "set ylabel 'm'\nplot 'bubble_metrics.csv' using 1:3 with linespoints title 'centroid height', "
      "'' using 1:4 with linespoints title 'equivalent diameter'\n"
      "set ylabel 'count'\nplot 'bubble_metrics.csv' using 1:6 with steps lw 2 title 'clusters'\n"
      "set ylabel 'circularity'\nset yrange [0:1.05]\nplot 'bubble_metrics.csv' using 1:5 with linespoints title 'circularity of the largest cluster'\n"
      "set yrange [*:*]\nset ylabel 'gas particles'\nplot 'bubble_metrics.csv' using 1:7 with steps lw 2 title 'left', "
      "'' using 1:8 with steps title 'in the largest cluster', '' using 1:9 with steps title 'escaped'\n"
      "unset multiplot\n";
  draw_chart(dir, "bubble_metrics.gp", gp);
}

}  // namespace mpsfx::cli
