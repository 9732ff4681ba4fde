// Bad command lines and damaged outputs, end to end (the cases an audit of the binary found accepted or
// misreported, 2026-12-24): every bad option value is a usage error (exit 64) whose one line names the option and
// the reason, NaN included; an unknown verb is named; a study's --replot refuses a CSV of another study; `info`
// finds a frame file cut short; the cache's files are the same bytes for the same run.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <sys/wait.h>

#include "../sim/scene_fixtures.h"
#include "app/cli_common.h"
#include "cli_runner.h"
#include "sim/cache/cache.h"

namespace fs = std::filesystem;
using namespace mpsfx;

namespace {
class CliUsage : public ::testing::Test {
protected:
  void SetUp() override {
    scene = dir.path() / "scene.json";
    nlohmann::json j = test::small_dambreak_json();
    j["name"] = "cli_usage";
    j["time"]["end"] = 0.05;
    std::ofstream(scene) << j.dump(2);
  }
  // A two-frame cache (t = 0 and 0.05 s at 20 fps).
  fs::path simulated(const std::string& name, int threads = 1) {
    const fs::path out = dir.path() / name;
    const auto r = test::run_mpsfx("simulate " + scene.string() + " -o " + out.string() + " -q --threads " +
                                       std::to_string(threads), dir.path());
    EXPECT_EQ(r.status, 0) << r.err;
    return out;
  }
  test::ScratchDir dir{"mpsfx_cli_usage_"};
  fs::path scene;
};
}  // namespace

TEST_F(CliUsage, BadOptionValuesAreUsageErrorsNamingTheOption) {
  const fs::path out = simulated("a");
  const std::string d = out.string(), s = scene.string();
  struct Case { std::string args, says; };
  const std::vector<Case> cases = {
      {"simulate " + s + " --until nan", "--until: must be a finite number, got nan"},
      {"simulate " + s + " --until -1", "--until: must be > 0, got -1"},
      {"simulate " + s + " -o ''", "--out: must not be empty"},
      {"run " + s + " -o ''", "--out: must not be empty"},
      {"surface " + d + " --voxel nan", "--voxel: must be a finite number"},
      {"surface " + d + " --max-memory nan", "--max-memory: must be a finite number"},
      {"surface " + d + " --frames 5:2", "--frames: \"5:2\": first frame 5 is after last frame 2"},
      {"export " + d + " --format vtk --frames abc", "--frames: "},
      {"render " + d + " --size 0x10", "--size: \"0x10\": width and height must be at least 1 pixel"},
      {"render " + d + " --size 10", "--size: \"10\": expected WIDTHxHEIGHT"},
      {"render " + d + " --embree-isa foo", "--embree-isa: foo not in"},
      {"movie " + d + " --fps nan", "--fps: must be a finite number"},
      {"movie " + d + " --fps -1", "--fps: must be in (0, 1000], got -1"},
      {"imgdiff a.png b.png --threshold nan", "--threshold: must be a finite number"},
      {"study bubble --until nan", "--until: must be a finite number"},
      // An empty value (an unset shell variable) is not "all frames" nor "this folder".
      {"export " + d + " --format vtk --frames ''", "--frames: must not be empty"},
      {"info ''", "DIR: must not be empty"},
      {"study bubble --scene ''", "--scene: must not be empty"},
      // A range the cache rules out: named by its option, like --voxel's checks against the scene.
      {"export " + d + " --format vtk --frames 50:60", "--frames: \"50:60\": no cached frame in this range"},
  };
  for (const auto& c : cases) {
    const auto r = test::run_mpsfx(c.args, dir.path());
    EXPECT_EQ(r.status, 64) << c.args << "\n" << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << c.args << "\n" << r.err;
  }
  // Nothing was written under the empty -o's fallback.
  EXPECT_FALSE(fs::exists("out/cli_usage"));
}

TEST_F(CliUsage, UnknownVerbIsNamed) {
  auto r = test::run_mpsfx("frobnicate", dir.path());
  EXPECT_EQ(r.status, 64);
  EXPECT_NE(r.err.find("unknown command \"frobnicate\" (commands: simulate, info"), std::string::npos) << r.err;
  r = test::run_mpsfx("study bogus", dir.path());  // was: "A subcommand is required"
  EXPECT_EQ(r.status, 64);
  EXPECT_NE(r.err.find("unknown command \"bogus\" (mpsfx study takes: dambreak, surface, bubble"), std::string::npos)
      << r.err;
}

// A run that was stopped (a kill, Ctrl-C) left a manifest that read like a finished one: the status is "running"
// until the run ends, and info says so.
TEST_F(CliUsage, InfoTellsAStoppedRunFromAFinishedOne) {
  const fs::path out = simulated("st");
  auto r = test::run_mpsfx("info " + out.string(), dir.path());
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("status      complete\n"), std::string::npos) << r.out;
  Manifest m = read_manifest(out);
  m.extra["status"] = "running";  // what the manifest holds between two frames of a run
  write_manifest(out, m);
  r = test::run_mpsfx("info " + out.string(), dir.path());
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("status      incomplete: the run that wrote it did not finish"), std::string::npos) << r.out;
  r = test::run_mpsfx("info --json " + out.string(), dir.path());
  EXPECT_EQ(nlohmann::json::parse(r.out).at("status"), "running");
  // A real stop: a 20 s dam break terminated after 2 s has written its first frames and says "running".
  nlohmann::json j = test::small_dambreak_json();
  j["name"] = "stopped";
  j["time"]["end"] = 20.0;
  const fs::path long_scene = dir.path() / "long.json", stopped = dir.path() / "stopped";
  std::ofstream(long_scene) << j.dump(2);
  const std::string cmd = "timeout -s TERM 2 " + std::string(MPSFX_BINARY) + " simulate " + long_scene.string() +
                          " -o " + stopped.string() + " -q --threads 1 >/dev/null 2>&1";
  const int raw = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(raw) && WEXITSTATUS(raw) == 124) << "the run was to be stopped by timeout: " << raw;
  const Manifest sm = read_manifest(stopped);
  EXPECT_GE(sm.frames.size(), 1u);
  EXPECT_EQ(sm.extra.value("status", std::string()), "running");
  r = test::run_mpsfx("info " + stopped.string(), dir.path());
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("status      incomplete"), std::string::npos) << r.out;
}

// A frame file of another run with the same index and count (a 100 fps run's frame 2, t = 0.02 s, in a 50 fps
// cache whose frame 2 is at 0.04 s) passed info and --verify; export then wrote two times for it.
TEST_F(CliUsage, InfoFindsAFrameWhoseTimeIsNotTheManifests) {
  const fs::path out = simulated("t");
  Manifest m = read_manifest(out);
  ASSERT_GE(m.frames.size(), 2u);
  m.frames.back().time += 0.5 / m.fps;  // the manifest now lists another time for the last frame
  write_manifest(out, m);
  const auto r = test::run_mpsfx("info " + out.string(), dir.path());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find(m.frames.back().file + ": holds frame " + std::to_string(m.frames.back().index) + " at t = "),
            std::string::npos) << r.err;
  EXPECT_NE(r.err.find("the manifest lists it at t = "), std::string::npos) << r.err;
}

TEST_F(CliUsage, EveryComputingVerbTakesThreads) {
  // movie hands the count to ffmpeg; imgdiff compares on one thread but takes the limit like every other verb; info
  // --verify decompresses every frame in parallel; study's kinds take it through study_common.h.
  for (const std::string verb : {"simulate", "surface", "render", "movie", "run", "export", "imgdiff", "info",
                                 "study dambreak", "study bubble", "study surface"}) {
    const auto r = test::run_mpsfx(verb + " --help", dir.path());
    EXPECT_EQ(r.status, 0) << verb;
    EXPECT_NE(r.out.find("--threads"), std::string::npos) << verb << ": " << r.out;
  }
}

TEST_F(CliUsage, EveryVerbThatShowsProgressTakesQuiet) {
  for (const std::string verb : {"simulate", "surface", "render", "export", "run"}) {
    const auto r = test::run_mpsfx(verb + " --help", dir.path());
    EXPECT_EQ(r.status, 0) << verb;
    EXPECT_NE(r.out.find("-q,--quiet"), std::string::npos) << verb << ": " << r.out;
  }
}

TEST_F(CliUsage, ReplotRefusesTheCsvOfAnotherStudyAndNamesABadField) {
  const fs::path docs = fs::path(MPSFX_SOURCE_DIR) / "docs" / "study";
  auto r = test::run_mpsfx("study dambreak --replot " + (docs / "surface_study.csv").string() + " -o " +
                               (dir.path() / "s").string(), dir.path());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("surface_study.csv: line 1: not the CSV of this study"), std::string::npos) << r.err;
  // A field that is not a number: file, line and column.
  std::string csv = test::slurp(docs / "dambreak_study.csv");
  const auto at = csv.find(",0.9480,");
  ASSERT_NE(at, std::string::npos) << "the committed study CSV changed: pick another field";
  csv.replace(at, 8, ",abc,");
  const fs::path bad = dir.path() / "bad.csv";
  std::ofstream(bad) << csv;
  r = test::run_mpsfx("study dambreak --replot " + bad.string() + " -o " + (dir.path() / "s").string(), dir.path());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("bad.csv: line 3, column 11: expected a number, got \"abc\""), std::string::npos) << r.err;
  // An empty file.
  std::ofstream(dir.path() / "empty.csv").close();
  r = test::run_mpsfx("study surface --replot " + (dir.path() / "empty.csv").string() + " -o " +
                          (dir.path() / "s").string(), dir.path());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("not the CSV of this study"), std::string::npos) << r.err;
}

TEST_F(CliUsage, InfoFindsAFrameCutShortAfterItsHeader) {
  const fs::path out = simulated("b");
  const Manifest m = read_manifest(out);
  ASSERT_GE(m.frames.size(), 2u);
  const fs::path frame = cache_dir(out) / m.frames.back().file;
  const std::string bytes = test::slurp(frame);
  // Cut in the particle data (the header, metadata and grid descriptor stay whole).
  std::ofstream(frame, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() - 100);
  const auto r = test::run_mpsfx("info " + out.string(), dir.path());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find(frame.filename().string() + ": the file ends early"), std::string::npos) << r.err;
}

TEST_F(CliUsage, TheSameRunWritesTheSameBytesWhateverTheThreadCount) {
  // OpenVDB puts a random id in each file's header; the cache's id is made from the file's contents instead.
  const fs::path a = simulated("one", 1), b = simulated("two", 2);
  const Manifest m = read_manifest(a);
  ASSERT_GE(m.frames.size(), 2u);
  for (const auto& f : m.frames)
    EXPECT_EQ(test::slurp(cache_dir(a) / f.file), test::slurp(cache_dir(b) / f.file)) << f.file;
}

TEST(CliValidators, NumbersAsCli11ReadsThemButNeverNaN) {
  const CLI::Validator positive = cli::positive_number();
  for (std::string s : {"1e-3", "+2", ".5", "3", "7.25"}) EXPECT_EQ(positive(s), "") << s;
  for (std::string s : {"nan", "-nan", "inf", "0", "-1", "abc", "", "+-2", "1x", "+"}) EXPECT_NE(positive(s), "") << s;
  std::string zero = "0";
  EXPECT_EQ(cli::number_in(0.0, 1000.0, true)(zero), "must be in (0, 1000], got 0");
  EXPECT_EQ(cli::non_negative_number()(zero), "");
}

TEST_F(CliUsage, ASecondWriterIntoTheSameDirectoryStopsAtOnce) {
  // This process holds the directory's lock, as a running `mpsfx run` would: every writing verb refuses it, naming
  // the holder, and writes nothing; once it is released the same command runs.
  const fs::path out = dir.path() / "busy";
  fs::create_directories(out);
  const int fd = ::open((out / ".mpsfx.lock").c_str(), O_RDWR | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  struct flock l {};
  l.l_type = F_WRLCK;
  l.l_whence = SEEK_SET;
  ASSERT_EQ(::fcntl(fd, F_SETLK, &l), 0);
  const std::string args = "simulate " + scene.string() + " -o " + out.string() + " -q --threads 1";
  auto r = test::run_mpsfx(args, dir.path());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("another mpsfx (process " + std::to_string(::getpid()) + ") is writing into this directory"),
            std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out / "cache"));
  r = test::run_mpsfx("run " + scene.string() + " -o " + out.string() + " -q --threads 1 --no-movie", dir.path());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("another mpsfx"), std::string::npos) << r.err;
  ::close(fd);  // released
  r = test::run_mpsfx(args, dir.path());
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_TRUE(fs::exists(out / "cache" / "manifest.json"));
}
