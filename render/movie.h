#pragma once
// `mpsfx movie`: DIR/frames/frame_NNNN.png -> DIR/movie.mp4 (H.264, yuv420p) with the ffmpeg executable.
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace mpsfx::render {

// The first executable `name` on the PATH given (colon-separated); empty if there is none.
std::filesystem::path find_executable(const std::string& name, const std::string& path_env);

struct MovieRequest {
  std::filesystem::path frames_dir;   // holds frame_NNNN.png, consecutive
  std::filesystem::path output;       // e.g. DIR/movie.mp4 (written atomically)
  double fps = 30.0;
  int crf = 18;                       // x264 quality (0 lossless .. 51)
  // ffmpeg's encoder threads (-threads; 0 = its own choice, all cores). x264's output is repeatable for a given
  // thread count, not across counts.
  int threads = 0;
  std::filesystem::path ffmpeg;       // empty: looked up on $PATH
  std::optional<std::pair<int, int>> frames;  // first and last frame to use; default: all in frames_dir
  // Where the frames' meshes (DIR/mesh) and particle cache (DIR/cache) are, if anywhere: a frame image older than
  // one of its meshes or its cache frame is an earlier simulation's picture, and refused.
  std::filesystem::path mesh_dir, cache_dir;
};

struct MovieSummary {
  int frames = 0;
  int first_frame = 0;
};

// The frame indices of the frame_NNNN.png files in `dir` (four or more digits), unsorted; none if `dir` is missing.
// make_movie assembles from these; `mpsfx movie` uses them to leave out frames a cache does not hold.
std::vector<int> frame_image_indices(const std::filesystem::path& dir);

// Errors (InputError): ffmpeg not found (naming the PATH searched and the Debian package), no frames, a gap in the
// numbering, different frame sizes, ffmpeg failing (its message quoted).
MovieSummary make_movie(const MovieRequest& req);

}  // namespace mpsfx::render
