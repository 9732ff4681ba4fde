#pragma once
// Drives an MPS solver through simulated time: adaptive steps that land exactly on output frame times,
// per-step statistics, and (run_to_cache) the particle cache with its manifest.
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include "sim/mps/solver.h"
#include "sim/mps/water_screen.h"
#include "sim/scene/scene.h"

namespace mpsfx {

// Totals over many steps.
struct RunStats {
  long steps = 0;
  double sim_time = 0.0;
  double wall_seconds = 0.0;       // stepping only (no output): whole steps, the choice of their length included
  double particle_steps = 0.0;     // sum over steps of fluid particle count
  double t_explicit = 0, t_neighbors = 0, t_density = 0, t_assembly = 0, t_solve = 0, t_correct = 0;
  long ppe_iterations = 0;
  double max_residual = 0.0;
  void add(const mps::StepStats& s);
  void merge(const RunStats& o);  // the totals of two runs one after the other
  double ppe_share() const { return wall_seconds > 0 ? (t_assembly + t_solve) / wall_seconds : 0.0; }
};

template <int D>
class Simulation {
public:
  explicit Simulation(const SceneSpec& scene);
  // Steps until time() == t (the last step is shortened to land on it). Throws DivergenceError.
  RunStats advance_to(double t);
  mps::MpsSolver<D>& solver() { return *solver_; }
  const mps::MpsSolver<D>& solver() const { return *solver_; }
  double time() const { return solver_->time(); }
  const SceneSpec& scene() const { return scene_; }
  // The scene's water-screen model (owned by the solver), or nullptr without a "bubble" block.
  const mps::WaterScreen<D>* water_screen() const { return screen_; }
  std::function<void(const mps::StepStats&)> on_step;  // optional observer

private:
  SceneSpec scene_;
  std::unique_ptr<mps::MpsSolver<D>> solver_;
  mps::WaterScreen<D>* screen_ = nullptr;
};

struct RunOptions {
  std::filesystem::path out_dir;
  double until = -1.0;    // < 0: the scene's end time
  bool progress = true;   // terminal progress / CI lines on stderr
};

struct RunResult {
  int frames_written = 0;
  RunStats stats;
  std::size_t fluid_particles = 0, wall_particles = 0;
  std::string note;  // how --until was met when it was not a frame time (empty otherwise)
  std::size_t stale_frames_removed = 0;  // cache frame files of an earlier run that the new manifest does not list
};

// simulate: writes DIR/cache/frame_NNNN.vdb and DIR/cache/manifest.json (updated after every frame, so it
// always describes the frames on disk). On divergence the manifest records the diagnosis, every frame written so
// far stays intact, and the DivergenceError propagates.
RunResult run_to_cache(const SceneSpec& scene, const RunOptions& opt);

}  // namespace mpsfx
