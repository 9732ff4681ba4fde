// `mpsfx study ... --replot`: redraws from a stored CSV into an output folder that need not exist yet (made, as by
// a full run), and names the path when it cannot be one.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "cli_runner.h"

namespace fs = std::filesystem;
using namespace mpsfx::test;

namespace {

RunResult study(const std::string& args, const fs::path& scratch) { return run_mpsfx("study " + args, scratch); }

// Rows of a study CSV (header excluded) and those whose `diverged` column (0-based index `col`) is 0.
std::pair<int, int> csv_rows(const fs::path& csv, int col) {
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  int all = 0, kept = 0;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    ++all;
    // Labels are quoted and hold no commas; split the rest by commas.
    int field = 0;
    std::string value;
    bool quoted = false;
    for (char ch : line + ",") {
      if (ch == '"') quoted = !quoted;
      else if (ch == ',' && !quoted) {
        if (field++ == col) break;
        value.clear();
      } else value += ch;
    }
    kept += value == "0";
  }
  return {all, kept};
}

int lines_of(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  int n = 0;
  while (std::getline(in, line))
    if (!line.empty() && line[0] != '#') ++n;
  return n;
}

}  // namespace

TEST(CliStudy, DambreakReplotMakesAMissingOutputFolder) {
  ScratchDir scratch("mpsfx_test_study_");
  const fs::path csv = fs::path(MPSFX_SOURCE_DIR) / "docs/study/dambreak_study.csv";
  ASSERT_TRUE(fs::exists(csv));
  const fs::path out = scratch.path() / "not" / "there";
  const RunResult r = study("dambreak --replot " + csv.string() + " -o " + out.string(), scratch.path());
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(out / "dambreak_study.gp"));
  // One plotted point per run that did not diverge (column 17 of the CSV).
  const auto [all, kept] = csv_rows(csv, 17);
  ASSERT_GT(all, 0);
  EXPECT_EQ(lines_of(out / "dambreak_study_points.dat"), kept);
}

TEST(CliStudy, SurfaceReplotMakesAMissingOutputFolder) {
  ScratchDir scratch("mpsfx_test_study_");
  const fs::path csv = fs::path(MPSFX_SOURCE_DIR) / "docs/study/surface_study.csv";
  ASSERT_TRUE(fs::exists(csv));
  const fs::path out = scratch.path() / "new" / "charts";
  const RunResult r = study("surface --replot " + csv.string() + " -o " + out.string(), scratch.path());
  ASSERT_EQ(r.status, 0) << r.err;
  // The CSV is rewritten from the rows read back: the same number of rows.
  EXPECT_EQ(csv_rows(out / "surface_study.csv", 0).first, csv_rows(csv, 0).first);
  EXPECT_TRUE(fs::exists(out / "surface_study.gp"));
}

TEST(CliStudy, ReplotIntoAFileOrFromAMissingCsvNamesThePath) {
  ScratchDir scratch("mpsfx_test_study_");
  const fs::path blocker = scratch.path() / "a_file";
  std::ofstream(blocker) << "x";
  for (const std::string which : {"dambreak", "surface"}) {
    const fs::path source = fs::path(MPSFX_SOURCE_DIR) / ("docs/study/" + which + "_study.csv");
    RunResult r = study(which + " --replot " + source.string() + " -o " + (blocker / "sub").string(),
                        scratch.path());
    EXPECT_EQ(r.status, 1) << which;
    EXPECT_NE(r.err.find((blocker / "sub").string()), std::string::npos) << r.err;
    const fs::path missing = scratch.path() / "missing.csv";
    r = study(which + " --replot " + missing.string() + " -o " + scratch.path().string(), scratch.path());
    EXPECT_EQ(r.status, 1) << which;
    EXPECT_NE(r.err.find(missing.string()), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("cannot open study CSV"), std::string::npos) << r.err;
  }
}
