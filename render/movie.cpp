#include "render/movie.h"

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <vector>

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>
#include <OpenImageIO/imageio.h>

#include "render/frame_scene.h"
#include "render/image.h"
#include "sim/cache/cache.h"
#include "sim/util/atomic_file.h"
#include "sim/util/error.h"

extern char** environ;

namespace fs = std::filesystem;

namespace mpsfx::render {

fs::path find_executable(const std::string& name, const std::string& path_env) {
  std::stringstream ss(path_env);
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    if (dir.empty()) continue;
    const fs::path p = fs::path(dir) / name;
    if (::access(p.c_str(), X_OK) == 0 && fs::is_regular_file(p)) return p;
  }
  return {};
}

// Runs argv[0] with argv, stderr captured into `err`; returns the exit status (-1: could not start).
static int run_process(const std::vector<std::string>& args, const fs::path& err_file) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, args[0].c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return -1;
  int status = 0;
  if (waitpid(pid, &status, 0) < 0) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

std::vector<int> frame_image_indices(const fs::path& dir) {
  std::vector<int> frames;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (const auto k = frame_index_of(e.path().filename().string(), "frame_", ".png")) frames.push_back(*k);
  return frames;
}

MovieSummary make_movie(const MovieRequest& req) {
  fs::path ffmpeg = req.ffmpeg;
  if (ffmpeg.empty()) {
    const char* path = std::getenv("PATH");
    ffmpeg = find_executable("ffmpeg", path ? path : "");
    if (ffmpeg.empty())
      throw InputError("ffmpeg", "", fmt::format("not found on PATH ({}); install it (Debian: apt-get install ffmpeg)",
                                                 path ? path : ""));
  } else if (::access(ffmpeg.c_str(), X_OK) != 0) {
    throw InputError(ffmpeg.string(), "", "ffmpeg is not an executable file");
  }
  if (!(req.fps > 0.0) || req.fps > 1000.0)
    throw InputError("--fps", fmt::format("{}", req.fps), "frame rate must be in (0, 1000]");

  // Frames: frame_NNNN.png, consecutive.
  std::error_code ec;
  if (!fs::is_directory(req.frames_dir, ec))
    throw InputError(req.frames_dir.string(), "", "frames directory does not exist (run `mpsfx render` first)");
  std::vector<int> frames = frame_image_indices(req.frames_dir);
  if (req.frames) {
    frames.erase(std::remove_if(frames.begin(), frames.end(),
                                [&](int f) { return f < req.frames->first || f > req.frames->second; }),
                 frames.end());
    std::sort(frames.begin(), frames.end());
    if (frames.empty() || frames.front() != req.frames->first)
      throw InputError(req.frames_dir.string(), fmt::format("frame {}", req.frames->first), "missing");
    if (frames.back() != req.frames->second)
      throw InputError(req.frames_dir.string(), fmt::format("frame {}", req.frames->second), "missing");
  }
  if (frames.empty()) throw InputError(req.frames_dir.string(), "", "no frame_NNNN.png files to assemble");
  std::sort(frames.begin(), frames.end());
  for (std::size_t i = 1; i < frames.size(); ++i)
    if (frames[i] != frames[i - 1] + 1)
      throw InputError(req.frames_dir.string(), fmt::format("frame {}", frames[i - 1] + 1),
                       fmt::format("missing from the sequence {}..{}", frames.front(), frames.back()));
  // No image older than its frame's meshes or cache frame (surfaced or simulated again, not rendered since).
  auto image = [&](int f) { return req.frames_dir / fmt::format("frame_{:04d}.png", f); };
  if (!req.cache_dir.empty())
    for (const int f : frames)
      if (const fs::path c = req.cache_dir / frame_file_name(f); is_older(image(f), c))
        throw InputError(image(f).string(), "",
                         fmt::format("is older than its cache frame {} (simulated again since this frame was "
                                     "rendered); render it again (`mpsfx render {}`)",
                                     c.string(), req.frames_dir.parent_path().string()));
  if (!req.mesh_dir.empty() && fs::is_directory(req.mesh_dir, ec)) {
    std::optional<MeshDirectory> meshes;
    try {
      meshes = scan_mesh_dir(req.mesh_dir);
    } catch (const InputError&) {
      // no mesh files: nothing to compare with
    }
    if (meshes)
      check_not_stale(*meshes, frames, image, true,
                      fmt::format("render it again (`mpsfx render {}`)", req.frames_dir.parent_path().string()));
  }
  // All frames must share one size (ffmpeg would fail on the first odd one, less clearly).
  int w0 = 0, h0 = 0;
  for (int f : frames) {
    const fs::path p = req.frames_dir / fmt::format("frame_{:04d}.png", f);
    auto in = OIIO::ImageInput::open(p.string());
    if (!in) throw InputError(p.string(), "", "unreadable frame: " + one_line(OIIO::geterror()));
    const int w = in->spec().width, h = in->spec().height;
    in->close();
    if (f == frames.front()) {
      w0 = w;
      h0 = h;
    } else if (w != w0 || h != h0) {
      throw InputError(p.string(), "", fmt::format("is {}x{}; frame {} is {}x{}", w, h, frames.front(), w0, h0));
    }
  }

  MovieSummary s;
  s.frames = static_cast<int>(frames.size());
  s.first_frame = frames.front();
  write_atomically(req.output, [&](const fs::path& tmp) {
    const fs::path err = tmp.string() + ".log";
    const std::vector<std::string> args = {
        ffmpeg.string(), "-hide_banner", "-loglevel", "error", "-nostdin", "-y",
        "-framerate", fmt::format("{}", req.fps), "-start_number", std::to_string(frames.front()),
        "-i", (req.frames_dir / "frame_%04d.png").string(), "-frames:v", std::to_string(frames.size()),
        // H.264 in yuv420p needs even sides: pad odd ones by a pixel.
        "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-pix_fmt", "yuv420p",
        "-crf", std::to_string(req.crf), "-threads", std::to_string(req.threads), "-movflags", "+faststart", "-f", "mp4", tmp.string()};
    const int rc = run_process(args, err);
    std::string msg;
    {
      std::ifstream in(err);
      std::stringstream ss;
      ss << in.rdbuf();
      msg = ss.str();
    }
    std::error_code ec2;
    fs::remove(err, ec2);
    while (!msg.empty() && (msg.back() == '\n' || msg.back() == '\r')) msg.pop_back();
    if (rc != 0)
      throw InputError(ffmpeg.string(), "", rc < 0 ? "could not be started" : fmt::format("failed (exit {}): {}", rc, msg));
  });
  return s;
}

}  // namespace mpsfx::render
