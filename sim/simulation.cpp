#include "sim/simulation.h"

#include <chrono>
#include <cmath>

#include <fmt/format.h>

#include "sim/scene/interfaces.h"

namespace mpsfx {

void RunStats::add(const mps::StepStats& s) {
  ++steps;
  sim_time += s.dt;
  wall_seconds += s.total();
  particle_steps += static_cast<double>(s.fluid);
  t_explicit += s.t_explicit;
  t_neighbors += s.t_neighbors;
  t_density += s.t_density;
  t_assembly += s.t_assembly;
  t_solve += s.t_solve;
  t_correct += s.t_correct;
  ppe_iterations += s.solve.iterations;
  max_residual = std::max(max_residual, s.solve.residual);
}

template <int D>
Simulation<D>::Simulation(const SceneSpec& scene) : scene_(scene) {
  using Vec = Eigen::Matrix<double, D, 1>;
  solver_ = std::make_unique<mps::MpsSolver<D>>(build_particles<D>(scene), material_props(scene), scene.solver,
                                                Vec(scene.gravity.head<D>()), Vec(scene.domain.min.head<D>()),
                                                Vec(scene.domain.max.head<D>()), scene.l0);
  for (const auto& w : scene.walls) {
    mps::WallGuard g;
    g.kind = w.shape == WallBlock::Shape::Tank ? mps::WallGuard::Kind::Tank : mps::WallGuard::Kind::Box;
    g.min = w.box.min;
    g.max = w.box.max;
    g.open_top = w.open_top;
    solver_->add_wall_guard(g);
  }
  screen_ = attach_interface_models<D>(scene_, *solver_);
}

template <int D>
RunStats Simulation<D>::advance_to(double t) {
  RunStats rs;
  // The interval to t is cut into equal steps no longer than the stable one, recomputed every step. Equal
  // steps matter: MPS turns the number-density error left by the previous step into pressure through 1/dt^2,
  // so a sudden short step (to land on a frame time) would become a velocity spike.
  while (solver_->time() < t - 1e-12 * std::max(1.0, t)) {
    const double left = t - solver_->time();
    const double dt_stable = solver_->stable_dt();
    const double k = std::ceil(left / dt_stable - 1e-9);
    const double dt = k <= 1.0 ? left : left / k;
    const mps::StepStats st = solver_->step(dt);
    rs.add(st);
    if (on_step) on_step(st);
  }
  return rs;
}

template class Simulation<2>;
template class Simulation<3>;

}  // namespace mpsfx
