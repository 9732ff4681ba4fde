#include "app/cli_common.h"

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <fcntl.h>
#include <unistd.h>
#include <thread>

#include <fmt/format.h>

#include "sim/cache/cache.h"
#include "sim/util/atomic_file.h"
#include "sim/util/error.h"
#include "sim/util/params.h"

namespace mpsfx::cli {

void add_threads_option(CLI::App& cmd, int& threads) {
  cmd.add_option("--threads", threads, "worker threads (0 = all cores)")->check(CLI::Range(0, 4096));
}

void add_quiet_flag(CLI::App& cmd, bool& quiet, const std::string& what) {
  cmd.add_flag("-q,--quiet", quiet, what.empty() ? std::string("no progress output")
                                                 : "no progress output (" + what + ")");
}

std::unique_ptr<tbb::global_control> limit_threads(int threads) {
  const int n = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, n);
}

std::optional<double> parse_number(std::string_view text) {
  // from_chars reads what strtod reads but a leading '+', which CLI11 itself would take.
  const std::size_t skip = text.size() > 1 && text[0] == '+' && text[1] != '-' ? 1 : 0;
  double x = 0.0;
  const auto [end, ec] = std::from_chars(text.data() + skip, text.data() + text.size(), x);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size()) return std::nullopt;
  return x;
}

CLI::Validator number_in(double lo, double hi, bool lo_open, bool hi_open) {
  const Range range{lo, hi, lo_open, hi_open};  // the scene files' ranges: the same words for the same bounds
  return CLI::Validator(
      [range](std::string& text) -> std::string {
        const std::optional<double> v = parse_number(text);
        if (!v) return "\"" + text + "\" is not a number";
        const double x = *v;
        if (!std::isfinite(x)) return "must be a finite number, got " + text;
        return range.contains(x) ? std::string() : fmt::format("must be {}, got {}", range.describe(), text);
      },
      "NUMBER " + range.describe());
}
CLI::Validator positive_number() { return number_in(0.0, INFINITY, true); }
CLI::Validator non_negative_number() { return number_in(0.0, INFINITY); }
CLI::Validator finite_number() { return number_in(-INFINITY, INFINITY); }

namespace {
// "\"text\": reason" of the InputError a parser throws on `text` (as it reads when the verb parses the option),
// or empty.
template <class Parse>
std::string parse_error(Parse&& parse, const std::string& text) {
  try {
    parse(text);
  } catch (const InputError& e) {
    return e.where() + ": " + e.reason();
  }
  return {};
}
}  // namespace

CLI::Validator frame_range_syntax() {
  return CLI::Validator(
      [](std::string& t) {
        // An empty value (an unset shell variable) read as "all frames"; all frames is --frames left out, or ':'.
        if (t.empty()) return std::string("must not be empty (for every frame leave it out, or give ':')");
        return parse_error([](const std::string& s) { parse_frame_range(s); }, t);
      },
      "A:B");
}
CLI::Validator image_size_syntax() {
  return CLI::Validator(
      [](std::string& t) {
        const std::string e = parse_error([](const std::string& s) { parse_image_size(s); }, t);
        if (!e.empty()) return e;
        const auto [w, h] = parse_image_size(t);
        return w >= 1 && h >= 1 ? std::string() : "\"" + t + "\": width and height must be at least 1 pixel";
      },
      "WxH");
}
CLI::Validator non_empty_path() {
  return CLI::Validator([](std::string& t) { return t.empty() ? std::string("must not be empty") : std::string(); },
                        "PATH");
}

OutputDirLock::OutputDirLock(const std::filesystem::path& dir) {
  ensure_writable_dir(dir);
  const std::filesystem::path file = dir / ".mpsfx.lock";
  fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw InputError(file.string(), "", std::string("cannot open the output directory's lock: ") + std::strerror(errno));
  struct flock l {};
  l.l_type = F_WRLCK;
  l.l_whence = SEEK_SET;
  if (::fcntl(fd_, F_SETLK, &l) == 0) return;
  struct flock who {};
  who.l_type = F_WRLCK;
  who.l_whence = SEEK_SET;
  const bool known = ::fcntl(fd_, F_GETLK, &who) == 0 && who.l_type != F_UNLCK;
  ::close(fd_);
  fd_ = -1;
  throw InputError(dir.string(), "",
                   known ? fmt::format("another mpsfx (process {}) is writing into this directory; wait for it to "
                                       "finish or give another output directory", who.l_pid)
                         : "another mpsfx is writing into this directory; wait for it to finish or give another output "
                           "directory");
}

OutputDirLock::~OutputDirLock() {
  if (fd_ >= 0) ::close(fd_);
}

std::filesystem::path default_out_dir(const std::string& scene_name) {
  return std::filesystem::path("out") / scene_name;
}

bool FrameRange::contains(int frame) const {
  return (!first || frame >= *first) && (!last || frame <= *last);
}

std::string FrameRange::describe() const {
  return (first ? std::to_string(*first) : "") + ":" + (last ? std::to_string(*last) : "");
}

FrameRange parse_frame_range(const std::string& text, const std::string& option) {
  const std::string where = "\"" + text + "\"";
  auto number = [&](std::string_view s, const char* which) -> std::optional<int> {
    if (s.empty()) return std::nullopt;
    if (s.front() == '-') throw InputError(option, where, std::string(which) + " frame must be >= 0");
    int v = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec == std::errc::result_out_of_range)
      throw InputError(option, where, std::string(which) + " frame is out of range");
    if (ec != std::errc() || end != s.data() + s.size())
      throw InputError(option, where,
                       std::string(which) + " frame \"" + std::string(s) +
                           "\" is not a whole number; expected A:B, A:, :B or A (inclusive frame indices)");
    return v;
  };
  FrameRange r;
  const auto colon = text.find(':');
  if (colon == std::string::npos) {
    r.first = r.last = number(text, "the");
    return r;
  }
  if (text.find(':', colon + 1) != std::string::npos)
    throw InputError(option, where, "expected A:B, A:, :B or A (one colon at most)");
  const std::string_view sv(text);
  r.first = number(sv.substr(0, colon), "first");
  r.last = number(sv.substr(colon + 1), "last");
  if (r.first && r.last && *r.first > *r.last)
    throw InputError(option, where, fmt::format("first frame {} is after last frame {}", *r.first, *r.last));
  return r;
}

std::pair<int, int> parse_image_size(const std::string& text, const std::string& option) {
  const std::string where = "\"" + text + "\"";
  const auto x = text.find('x');
  auto side = [&](std::string_view s) {
    int v = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || ec != std::errc() || end != s.data() + s.size())
      throw InputError(option, where, "expected WIDTHxHEIGHT in pixels, e.g. 1280x720");
    return v;
  };
  if (x == std::string::npos) throw InputError(option, where, "expected WIDTHxHEIGHT in pixels, e.g. 1280x720");
  const std::string_view sv(text);
  return {side(sv.substr(0, x)), side(sv.substr(x + 1))};
}

void warn_if_unfinished(const Manifest& m, const std::filesystem::path& out_dir, const std::string& verb) {
  if (!m.extra.is_object() || !m.extra.contains("status") || !m.extra["status"].is_string()) return;
  const std::string status = m.extra["status"].get<std::string>();
  if (status == "complete") return;
  const std::string span = m.frames.empty() ? std::string("no frames")
                                            : fmt::format("{} frame(s), to t = {:g} s", m.frames.size(),
                                                          m.frames.back().time);
  if (status == "diverged")
    std::fprintf(stderr, "%s: warning: the simulation in %s diverged (%s); its %s are used\n", verb.c_str(),
                 cache_dir(out_dir).string().c_str(),
                 m.extra.value("diagnosis", std::string("no diagnosis")).c_str(), span.c_str());
  else
    std::fprintf(stderr, "%s: warning: the simulation in %s did not finish (status \"%s\": stopped, or still "
                 "running); its %s are used\n", verb.c_str(), cache_dir(out_dir).string().c_str(), status.c_str(),
                 span.c_str());
}

std::vector<FrameRecord> select_frames(const Manifest& m, const FrameRange& range,
                                       const std::filesystem::path& out_dir) {
  std::vector<FrameRecord> out;
  for (const auto& f : m.frames)
    if (range.contains(f.index)) out.push_back(f);
  if (out.empty()) {
    const std::string held = m.frames.empty() ? std::string("no frames")
                                              : fmt::format("frames {}..{}", m.frames.front().index,
                                                            m.frames.back().index);
    // An empty cache is bad input (exit 1); a range that misses the frames it holds is a value the cache rules out,
    // named by its option (exit 64, as the README's rule has it).
    if (m.frames.empty())
      throw InputError((cache_dir(out_dir) / "manifest.json").string(), "--frames " + range.describe(),
                       "no cached frame in this range (the cache holds no frames)");
    throw InputError("--frames", "\"" + range.describe() + "\"",
                     "no cached frame in this range (the cache " + cache_dir(out_dir).string() + " holds " + held + ")");
  }
  return out;
}

}  // namespace mpsfx::cli
