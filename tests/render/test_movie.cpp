// `mpsfx movie`: H.264 yuv420p MP4 from the frames, checked with ffprobe; clear errors otherwise.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "fixtures.h"
#include "render/movie.h"
#include "sim/util/error.h"

using namespace mpsfx;
using namespace mpsfx::render;
using mpsfx::render::test::TempDir;

namespace {

void frames(const std::filesystem::path& dir, std::initializer_list<int> which, int w = 33, int h = 17) {
  std::filesystem::create_directories(dir);
  for (int f : which) {
    Image img(w, h);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) img.at(x, y)[f % 3] = static_cast<float>(x) / w;
    write_png(dir / fmt::format("frame_{:04d}.png", f), img);
  }
}

nlohmann::json probe(const std::filesystem::path& movie) {
  const std::string cmd = "ffprobe -v error -count_frames -select_streams v:0 -show_entries "
                          "stream=codec_name,pix_fmt,width,height,nb_read_frames,avg_frame_rate -of json '" +
                          movie.string() + "'";
  std::unique_ptr<FILE, int (*)(FILE*)> p(popen(cmd.c_str(), "r"), pclose);
  std::string out;
  char buf[4096];
  while (p && fgets(buf, sizeof buf, p.get())) out += buf;
  return nlohmann::json::parse(out)["streams"][0];
}

}  // namespace

TEST(Movie, AssemblesH264Yuv420pWithEvenSides) {
  if (find_executable("ffmpeg", std::getenv("PATH") ? std::getenv("PATH") : "").empty())
    GTEST_SKIP() << "ffmpeg is not installed";
  TempDir d("movie");
  frames(d.path() / "frames", {5, 6, 7});
  MovieRequest r;
  r.frames_dir = d.path() / "frames";
  r.output = d.path() / "movie.mp4";
  r.fps = 24;
  const MovieSummary s = make_movie(r);
  EXPECT_EQ(s.frames, 3);
  EXPECT_EQ(s.first_frame, 5);
  const nlohmann::json st = probe(r.output);
  EXPECT_EQ(st["codec_name"], "h264");
  EXPECT_EQ(st["pix_fmt"], "yuv420p");
  EXPECT_EQ(st["width"], 34);  // padded to even
  EXPECT_EQ(st["height"], 18);
  EXPECT_EQ(st["nb_read_frames"], "3");
  EXPECT_EQ(st["avg_frame_rate"], "24/1");
  for (const auto& e : std::filesystem::directory_iterator(d.path()))
    EXPECT_NE(e.path().filename().string().front(), '.') << "temporary left behind: " << e.path();
}

TEST(Movie, ClearErrors) {
  TempDir d("movie_bad");
  MovieRequest r;
  r.frames_dir = d.path() / "frames";
  r.output = d.path() / "movie.mp4";
  r.ffmpeg = d.path() / "no-ffmpeg-here";
  try {
    make_movie(r);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ffmpeg"), std::string::npos);
  }
  EXPECT_TRUE(find_executable("ffmpeg", (d.path() / "empty").string()).empty());
  r.ffmpeg.clear();
  if (find_executable("ffmpeg", std::getenv("PATH") ? std::getenv("PATH") : "").empty()) GTEST_SKIP();
  EXPECT_THROW(make_movie(r), InputError);  // no frames directory
  frames(r.frames_dir, {0, 1, 3});
  try {
    make_movie(r);
    FAIL() << "gap accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), "frame 2");
  }
  std::filesystem::remove(r.frames_dir / "frame_0003.png");
  frames(r.frames_dir, {2}, 20, 20);
  EXPECT_THROW(make_movie(r), InputError);  // frame 2 has another size
  r.fps = 0;
  EXPECT_THROW(make_movie(r), InputError);
  EXPECT_FALSE(std::filesystem::exists(r.output));
}
