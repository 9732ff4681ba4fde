#pragma once
// Pieces every verb shares: --threads, output-directory rules, error reporting.
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <tbb/global_control.h>

namespace mpsfx::cli {

// Adds --threads N (0 = all cores). Results never depend on N beyond what each verb documents.
void add_threads_option(CLI::App& cmd, int& threads);
// -q/--quiet: no progress output (`what` says what is still printed, if anything).
void add_quiet_flag(CLI::App& cmd, bool& quiet, const std::string& what = "");
// Holds the TBB limit for the duration of a verb.
std::unique_ptr<tbb::global_control> limit_threads(int threads);

// Checks for numeric options. CLI11's Range and PositiveNumber let NaN through (every comparison with it is false)
// and word the bounds of a floating range as 300-digit numbers; these reject NaN and infinity and say the range
// as in a scene error ("must be > 0", "must be in [0, 4]").
CLI::Validator number_in(double lo, double hi, bool lo_open = false, bool hi_open = false);
// The number `text` spells as a whole (what strtod reads, a leading '+' included; "nan" and "inf" too), or none.
std::optional<double> parse_number(std::string_view text);
CLI::Validator positive_number();      // finite and > 0
CLI::Validator non_negative_number();  // finite and >= 0
CLI::Validator finite_number();
// The syntax of --frames (parse_frame_range) and --size (parse_image_size), and a path that is not empty, checked
// while the command line is parsed: a usage error (exit 64) like any other bad option value.
CLI::Validator frame_range_syntax();
CLI::Validator image_size_syntax();
CLI::Validator non_empty_path();

// Holds DIR/.mpsfx.lock (a POSIX record lock) while a verb writes into DIR: a second mpsfx writing into the same
// DIR at the same time stops at once with an error naming the process that holds it (two runs there did all the
// work twice and could interleave their files). The system drops the lock when the process ends, however it ends;
// the empty file stays. Creates DIR when it does not exist.
class OutputDirLock {
public:
  explicit OutputDirLock(const std::filesystem::path& dir);
  ~OutputDirLock();
  OutputDirLock(const OutputDirLock&) = delete;
  OutputDirLock& operator=(const OutputDirLock&) = delete;

private:
  int fd_ = -1;
};

// out/<scene name> unless -o was given.
std::filesystem::path default_out_dir(const std::string& scene_name);

// An inclusive range of frame indices; an absent end is open.
struct FrameRange {
  std::optional<int> first, last;
  bool contains(int frame) const;
  std::string describe() const;  // "5:10", "5:", ":10", ":" (all)
};
// Parses --frames: "A:B" (A..B inclusive), "A:" (A onwards), ":B" (up to B), ":" or "" (all), "A" (just A).
// Frame numbers are integers >= 0. Throws InputError(option, "\"text\"", reason) on anything else or if A > B.
FrameRange parse_frame_range(const std::string& text, const std::string& option = "--frames");

// Parses --size: "WIDTHxHEIGHT" in whole pixels. Throws InputError(option, "\"text\"", reason) on anything else;
// the range of each side is the renderer's to check.
std::pair<int, int> parse_image_size(const std::string& text, const std::string& option = "--size");

}  // namespace mpsfx::cli

namespace mpsfx {
struct Manifest;
struct FrameRecord;
}  // namespace mpsfx

namespace mpsfx::cli {
// The manifest's frames inside `range`, in order. Throws InputError naming the manifest if none is.
std::vector<FrameRecord> select_frames(const Manifest& m, const FrameRange& range,
                                       const std::filesystem::path& out_dir);
// A warning on stderr when the cache's run did not complete (it diverged, or was stopped), so that its frames are
// not taken for a whole run's; nothing for a complete cache or one from before the status was recorded.
void warn_if_unfinished(const Manifest& m, const std::filesystem::path& out_dir, const std::string& verb);
}  // namespace mpsfx::cli

// Every verb registers itself on the root app; each lives in its own verb_<name>.cpp.
namespace mpsfx::cli {
void add_simulate(CLI::App& app, int& exit_code);
void add_info(CLI::App& app, int& exit_code);
void add_export(CLI::App& app, int& exit_code);
void add_surface(CLI::App& app, int& exit_code);
void add_render(CLI::App& app, int& exit_code);
void add_movie(CLI::App& app, int& exit_code);
void add_imgdiff(CLI::App& app, int& exit_code);
void add_run(CLI::App& app, int& exit_code);
void add_study(CLI::App& app, int& exit_code);
// Studies register under `mpsfx study`.
void add_study_dambreak(CLI::App& study, int& exit_code);
void add_study_surface(CLI::App& study, int& exit_code);
void add_study_bubble(CLI::App& study, int& exit_code);
}  // namespace mpsfx::cli
