#pragma once
// Water screen over a rising bubble, its rupture, and gas leaving through the free surface.
//
// After every step (ForceModel::after_step):
//  1. Gas clusters: connected components of gas particles (link distance `cluster_link`).
//  2. Screen: free-surface liquid particles (the solver's Dirichlet flags) open to the sky (no fluid above them,
//     +y up) with a gas particle of the cluster within the number-density radius: the thin water film between
//     the bubble and the atmosphere.
//  3. Rupture ("laplace_capacity"): a film has two surfaces, so it holds a pressure difference of at most
//     2 sigma kappa (Young-Laplace, kappa = 1/R in 2D, 2/R in 3D, R the bubble's equivalent radius). When the
//     bubble's mean gas pressure exceeds that (the atmosphere is p = 0), the screen breaks: the burst time is
//     recorded and the gas next to the screen leaves; the film, no longer held up, falls back as droplets.
//  4. Escape: gas particles on the free surface next to open-sky liquid (in contact with the atmosphere) leave
//     the simulation, counted.
#include <string>
#include <vector>

#include "sim/mps/solver.h"

namespace mpsfx::mps {

struct WaterScreenSettings {
  enum class Rupture { None, LaplaceCapacity };
  std::vector<char> gas;     // by material
  std::vector<char> liquid;  // by material
  double sigma = 0.0;        // N/m (0: no film strength; rupture as soon as a screen forms under pressure)
  Rupture rupture = Rupture::LaplaceCapacity;
  bool escape = true;        // gas on the free surface leaves the simulation
  double cluster_link = 1.5; // l0
};

struct ScreenEvent {
  double time = 0.0;
  std::string what;  // "burst" or "escape"
  std::size_t particles = 0;
  double pressure = 0.0, capacity = 0.0;  // Pa (burst)
};

template <int D>
class WaterScreen final : public ForceModel<D> {
public:
  using Vec = typename ForceModel<D>::Vec;
  WaterScreen(WaterScreenSettings s, double l0) : s_(std::move(s)), l0_(l0) {}
  std::string name() const override { return "water_screen"; }
  void accelerate(const ForceContext<D>&, std::vector<Vec>&) override {}
  void after_step(MpsSolver<D>& solver) override;

  double burst_time() const { return burst_time_; }
  std::size_t escaped() const { return escaped_; }
  std::size_t screen_particles() const { return screen_; }  // in the last step
  const std::vector<ScreenEvent>& events() const { return events_; }

private:
  WaterScreenSettings s_;
  double l0_;
  double burst_time_ = -1.0;
  std::size_t escaped_ = 0, screen_ = 0;
  std::vector<std::uint32_t> burst_ids_;  // gas particle ids of burst clusters (sorted)
  std::vector<ScreenEvent> events_;
};

}  // namespace mpsfx::mps
