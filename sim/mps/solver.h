#pragma once
// The semi-implicit MPS step (Koshizuka & Oka 1996), one code for 2D and 3D:
//   explicit viscosity + gravity -> temporary positions -> collision treatment -> number density ->
//   free-surface detection -> pressure Poisson equation (Dirichlet p = 0 on the surface) ->
//   pressure-gradient correction of velocity and position.
#include <chrono>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "sim/mps/kernel.h"
#include "sim/mps/linear_solver.h"
#include "sim/mps/neighbor_grid.h"
#include "sim/mps/operators.h"
#include "sim/mps/particles.h"

namespace mpsfx::mps {

struct SolverSettings {
  enum class Source { KoshizukaOka1996, TanakaMasunaga2010 };   // "standard", "mixed"
  enum class Laplacian { KoshizukaOka1996, KhayyerGotoh2010 };  // "standard", "higher_order"
  enum class SurfaceAux { None, NeighbourCount, Centroid };

  Source source = Source::KoshizukaOka1996;
  Laplacian laplacian = Laplacian::KoshizukaOka1996;
  std::string linear_solver = "iccg";
  double tolerance = 1e-8;
  int max_iterations = 2000;
  double mixed_gamma = 0.01;
  double relaxation = 0.2;
  double compressibility = 4.5e-10;  // 1/Pa
  double re_number_density = 2.1, re_gradient = 2.1, re_laplacian = 3.1;  // in units of l0
  // The neighbour lists reach at least this far (l0; 0: the largest re above): a force model with a wider stencil
  // (surface_tension.radius) reads its pairs from the same lists. Every pass filters its pairs by its own radius.
  double list_radius = 0.0;
  double surface_threshold = 0.97;
  SurfaceAux surface_aux = SurfaceAux::NeighbourCount;
  double neighbour_count_ratio = 0.85;
  double centroid_offset = 0.2;  // in units of l0
  double courant = 0.2;
  // > 0: particles with no neighbour within the lists' radius (spray: nothing but gravity acts on them) take their
  // own Courant number instead of `courant` (solver.cpp scan, dt_from); 0: every fluid particle takes `courant`.
  double spray_courant = 0.0;
  // How `courant` limits the step. "speed": dt <= courant l0 / max |v| over the fluid (Koshizuka & Oka's Courant
  // condition). "closing": dt <= courant / the largest closing rate of a pair in the neighbour lists,
  // -(v_j - v_i).(x_j - x_i) / |x_j - x_i|^2 where > 0 (no pair closes by more than the fraction courant of its
  // distance; particle-wall pairs included), so a block moving as one is not limited by its speed; plus a cap for
  // the pairs not yet in each other's lists (farther apart than h): dt <= 2 absolute_courant l0 / the velocities'
  // spread (the diagonal of the box of every particle's velocity, walls' included, at least 2 velocity_scale),
  // which keeps them at least h - 2 absolute_courant l0 apart after the step. Up to the walls' frame, Galilean
  // invariant (solver.cpp scan and dt_from; docs/performance.md, session 19).
  enum class CourantRule { Speed, Closing };
  CourantRule courant_rule = CourantRule::Speed;
  double absolute_courant = 0.6;  // scene default: 0.6 or the bound (h/l0 - collision_distance)/2 if lower
  // The Courant limit uses max(|v|max, velocity_scale): a fluid at rest must not take huge steps, since the
  // number-density error gravity builds up in one step grows with dt^2. Default: free-fall speed over the
  // fluid's initial height, sqrt(2 g H).
  double velocity_scale = 0.0;
  double diffusion_number = 0.2;
  double dt_max = 0.01;
  double dt_fixed = 0.0;  // > 0: fixed time step
  double collision_distance = 0.5;  // in units of l0
  double restitution = 0.2;
  bool clamp_negative_pressure = true;
  double max_velocity = 100.0;  // m/s, divergence bound
  int reorder_interval = 10;    // steps between cell-order sorts of the particle arrays
  // Fluids of different densities in one PPE (sim/mps/two_phase.h): "pair_mean" weights the PPE Laplacian and the
  // pressure gradient by 1/rho_ij, rho_ij = (rho_i + rho_j)/2 (Shakibaeinia & Jin 2012); "own" is single-phase MPS
  // left unchanged (each particle's own density), the baseline that fails at large density ratios.
  enum class PpeDensity { PairMean, Own };
  PpeDensity ppe_density = PpeDensity::PairMean;
  // "laplacian": the MPS Laplacian PPE (Koshizuka & Oka 1996) and the p_j - p_min gradient. "projection": the exact
  // projection D M^-1 D^T p = (s - D u*)/dt with the MPS divergence D and the momentum-conserving gradient -D^T
  // (sim/mps/projection.cpp); there ppe_density pair_mean means M holds the interface-smoothed densities.
  enum class PpeOperator { Laplacian, Projection };
  PpeOperator ppe_operator = PpeOperator::Laplacian;
  // Projection only: where the density source acts. "velocity": s enters D u = s (default). "position": D u = 0
  // exactly and the number density is corrected by a displacement M^-1 D^T q with (A + eps diag A) q = s dt,
  // eps = density_regularisation, which bounds the part of s that no displacement can reach.
  // "position_uniform": the same displacement without the inverse masses, D^T q with (D D^T + eps diag) q = s dt: a
  // geometric repair of the particle distribution that moves gas and liquid alike (docs/bubble.md).
  enum class ProjectionDensity { Velocity, Position, PositionUniform };
  ProjectionDensity projection_density = ProjectionDensity::Velocity;
  // Projection only: the divergence D (and so the gradient -D^T). "mps": the MPS divergence of Koshizuka & Oka
  // (1996) in every row. "corrected": every row with the shape correction of sim/mps/projection.cpp (exact for
  // linear fields on any particle arrangement; without it the projection locks: a bubble rises 2.6x too slowly).
  // "corrected_liquid": the correction in every row but those of gas particles (MaterialProps::gas), which keep the
  // MPS form: the correction alone lets water flood a bubble of air (docs/bubble.md). "corrected_bulk": only the
  // rows of non-gas particles with no gas particle within re_gradient are corrected; the interface's two sides keep
  // the MPS form (the water/air bubble scenes: docs/bubble.md). Without gas both are "corrected".
  enum class ProjectionDivergence { Mps, Corrected, CorrectedLiquid, CorrectedBulk };
  ProjectionDivergence projection_divergence = ProjectionDivergence::Mps;
  // Projection only: "zero_sum" closes the MPS rows' control volumes (sim/mps/projection.cpp): a uniform pressure
  // then pushes no particle and the divergence obeys a discrete divergence theorem. "none": the MPS pair vectors.
  enum class ProjectionClosure { None, ZeroSum };
  ProjectionClosure projection_closure = ProjectionClosure::None;
  // The fraction of the closure's correction on the pairs that touch a particle at an interface between two fluids
  // (1: all; other pairs are always closed fully; sim/mps/projection.cpp). Below 1 a uniform pressure keeps part of
  // the MPS rows' push there, a repulsion that keeps the two fluids from interpenetrating.
  double projection_closure_fraction = 1.0;
  double density_regularisation = 0.1;
  double shifting = 0.0;  // C of the Fickian particle shift (solver.cpp shift_particles); 0 = off  // eps: projection matrix + eps x the Laplacian PPE matrix
  // Interface density smoothing (two_phase.h, pair_mean only): a particle's own density weighs like this many
  // nearest neighbours.
  double density_smoothing_self = 1.0;
};

struct MaterialProps {
  std::string name;
  bool is_wall = false;
  double density = 1000.0;   // kg/m^3 (walls: the reference fluid density)
  double viscosity = 0.0;    // dynamic, Pa s
  bool slip = false;         // walls only
  // Gas of a bubble (sim/mps/water_screen.h): never a Dirichlet p = 0 particle. A gas particle that fails the
  // free-surface test inside the liquid sits at a spread-out interface, not at the atmosphere; pinning it to p = 0
  // would pin the whole bubble (its 1/rho coefficients are ~800x the water's) and collapse it. Gas that does touch
  // the atmosphere leaves the simulation instead (WaterScreen's escape).
  bool gas = false;
};

// A wall's geometry, as a last-resort guard: particle walls have gaps between their lattice sites that a fast
// particle can slip through. After every step a fluid particle found inside a wall is put back on its face and
// loses the velocity that carried it in.
struct WallGuard {
  enum class Kind { Tank, Box } kind = Kind::Tank;  // Tank: fluid stays inside min..max; Box: outside
  Eigen::Vector3d min = Eigen::Vector3d::Zero(), max = Eigen::Vector3d::Zero();
  bool open_top = true;  // tank only
};

struct StepStats {
  double dt = 0.0;
  double vmax = 0.0;
  std::size_t fluid = 0, active_walls = 0, surface = 0, unknowns = 0, nonzeros = 0, removed = 0, guarded = 0;
  SolveStats solve;
  // Kinetic energy (per unit depth in 2D, material densities, J) at the step's start, after the explicit step and
  // collisions (u*), and after the pressure correction: the pressure's share of the energy budget.
  double ke_begin = 0, ke_star = 0, ke_end = 0;
  // Wall-clock seconds of each phase, and of the whole step (the phases and the energy and count reductions
  // between them).
  double t_explicit = 0, t_neighbors = 0, t_density = 0, t_assembly = 0, t_solve = 0, t_correct = 0;
  double t_step = 0;
  double total() const { return t_step; }
};

template <int D>
class MpsSolver;

// What an explicit force model sees: the state before the explicit step, with neighbour lists from the previous
// step's temporary positions (distances must be recomputed from x).
template <int D>
struct ForceContext {
  const Particles<D>& particles;
  const NeighborList& neighbors;
  const std::vector<MaterialProps>& materials;
  const LatticeConstants& lattice_n;    // number-density radius
  const LatticeConstants& lattice_lap;  // Laplacian radius
  double l0;
  double dt;
};

// An explicit acceleration (surface tension, elasticity, ...) added to viscosity and gravity in the explicit
// step. One class per method, named after its source (e.g. SurfaceTension_Kondo2007).
template <int D>
class ForceModel {
public:
  using Vec = Eigen::Matrix<double, D, 1>;
  virtual ~ForceModel() = default;
  virtual std::string name() const = 0;
  // Adds this model's acceleration (m/s^2) of every fluid particle to acc.
  virtual void accelerate(const ForceContext<D>& ctx, std::vector<Vec>& acc) = 0;
  // The largest stable time step this model allows now (e.g. the capillary limit); infinity if none.
  virtual double max_dt(const Particles<D>& p, double l0) const { return std::numeric_limits<double>::infinity(); }
  // Called after every completed step (diagnostics, topology changes such as removing particles).
  virtual void after_step(MpsSolver<D>& solver) {}
};

template <int D>
class MpsSolver {
public:
  using Vec = Eigen::Matrix<double, D, 1>;

  MpsSolver(Particles<D> particles, std::vector<MaterialProps> materials, SolverSettings settings, Vec gravity,
            Vec domain_min, Vec domain_max, double l0);

  // The time step the stability limits allow now (Courant, viscous diffusion, dt_max), or dt_fixed.
  double stable_dt() const;
  // Advances by dt. Throws DivergenceError (with step, time, particle ids, quantity) when the state blows up.
  StepStats step(double dt);
  // One step towards a time `left` seconds ahead: left / ceil(left / stable_dt()) (all of it if that is <= 1), so
  // an interval is covered in equal steps. The same result as step(that dt), with the stable step found in the
  // pass that computes the step's viscous accelerations (its time counted in t_explicit).
  StepStats step_toward(double left);

  const Particles<D>& particles() const { return p_; }
  Particles<D>& particles() { return p_; }
  double time() const { return time_; }
  long steps() const { return steps_; }
  std::size_t removed_total() const { return removed_total_; }
  const SolverSettings& settings() const { return s_; }
  const LatticeConstants& lattice_n() const { return cn_; }
  const LatticeConstants& lattice_lap() const { return cl_; }
  // Scratch memory held between steps (neighbour lists, grid, PPE), for benchmarks.
  std::size_t scratch_bytes() const;

  void add_force(std::unique_ptr<ForceModel<D>> f) { forces_.push_back(std::move(f)); }
  void add_wall_guard(const WallGuard& g) { guards_.push_back(g); }
  // Particle i is removed at the start of the next step (counted in removed_total()).
  void mark_for_removal(std::size_t i) {
    if (i >= p_.size()) return;
    remove_.resize(p_.size(), 0);
    remove_[i] = 1;
  }
  // 1 for the particles marked so far (indexed like particles(); may be shorter: unmarked beyond).
  const std::vector<char>& pending_removal() const { return remove_; }
  // A fluid particle at a finite position outside the domain leaves at the start of the next step.
  bool leaves_domain(std::size_t i) const {
    const Vec& x = p_.x[i];
    return is_fluid(i) && x.allFinite() && !((x.array() >= dmin_.array()).all() && (x.array() <= dmax_.array()).all());
  }
  // Free-surface flags of the last step (1 = Dirichlet p = 0), and the neighbour lists of the last step.
  const std::vector<char>& surface_flags() const { return surface_; }
  // The free-surface test itself (number density and auxiliary criterion), before gas particles are exempted from
  // the Dirichlet condition: a gas particle flagged here is in contact with the atmosphere.
  const std::vector<char>& exposed_flags() const { return exposed_; }
  const std::vector<MaterialProps>& materials() const { return mats_; }
  const NeighborList& neighbors() const { return nl_; }

  // Phases, public for the benchmarks and tests.
  void build_neighbors();
  void compute_number_density();
  // The number density's pair weights, for a pass at the same positions with influence radius re; nullptr when
  // that radius is another (the pass then computes its own).
  const double* pair_weights(double re) const {
    return re == cn_.re && pair_w_.size() == nl_.index.size() ? pair_w_.data() : nullptr;
  }
  void detect_surface();
  void assemble_ppe(double dt);
  SolveStats solve_ppe();
  // The projection's divergence D of the last step (PPE rows x D * velocity unknowns; empty for the Laplacian PPE)
  // and the velocity unknown of particle i (-1: none), for tests of the operator.
  const Eigen::SparseMatrix<double, Eigen::RowMajor>& projection_divergence_matrix() const { return div_; }
  const std::vector<int>& projection_velocity_index() const { return vel_index_; }

private:
  bool is_fluid(std::size_t j) const { return p_.type[j] == ParticleType::Fluid; }
  bool has_pressure(std::size_t j) const { return p_.type[j] != ParticleType::DummyWall; }
  double rho(std::size_t i) const { return mats_[p_.material[i]].density; }
  double mu(std::size_t i) const { return mats_[p_.material[i]].viscosity; }
  // The largest speeds and closing rate the step limits need (stable_dt), from the state at a step's start.
  struct StepLimits {
    double bulk = 0.0, spray = 0.0;  // largest |v|, largest |v| of spray (speed rule)
    double closing = 0.0;            // largest closing rate of a pair, 1/s (closing rule)
    Vec vlo = Vec::Constant(std::numeric_limits<double>::infinity()), vhi = -vlo;  // every velocity's box (closing)
  };
  // One pass over the particles: the limits (when `limits`) and, when acc is given, each fluid particle's viscous
  // + gravity acceleration written to (*acc)[i].
  StepLimits scan(std::vector<Vec>* acc, bool limits) const;
  double dt_from(const StepLimits& lim) const;
  void prepare_accelerations();  // sizes dv_ for scan (zeroed where forces may add to walls' entries)
  StepStats step_from(double dt, bool accelerations_ready, std::chrono::steady_clock::time_point t_begin,
                      double t_scan);
  void explicit_step(double dt, bool accelerations_ready);
  void remove_and_reorder();
  void collisions(double dt);
  void correct(double dt);
  void assemble_projection(double dt);  // ppe_operator = projection (sim/mps/projection.cpp)
  void correct_projection(double dt);
  void shift_particles();
  bool projection() const { return s_.ppe_operator == SolverSettings::PpeOperator::Projection; }
  void pin_isolated_clusters();
  double list_radius() const;  // h of the neighbour lists, m
  void check(double dt) const;
  double kinetic_energy() const;
  std::size_t apply_wall_guards();

  Particles<D> p_;
  std::vector<MaterialProps> mats_;
  SolverSettings s_;
  Vec g_, dmin_, dmax_;
  double l0_;
  LatticeConstants cn_, cg_, cl_;
  LaplacianCoeff lap_ppe_, lap_visc_;
  bool multi_density_ = false;  // fluids of more than one density: two-phase pressure gradient
  std::vector<double> rho_s_;   // two-phase: density smoothed across the interface (two_phase.h)
  double time_ = 0.0;
  long steps_ = 0;
  std::size_t removed_total_ = 0, removed_step_ = 0;
  bool need_reorder_ = true;
  std::unique_ptr<LinearSolver> solver_;
  std::vector<std::unique_ptr<ForceModel<D>>> forces_;
  std::vector<char> remove_;
  std::vector<WallGuard> guards_;

  // Scratch state (rebuilt every step).
  NeighborGrid<D> grid_;
  NeighborList nl_;
  std::vector<double> pair_w_;  // w(r_ij) of nl_'s entries for the number-density radius, until positions change
  std::vector<char> need_;      // has a neighbour list: fluid, and walls near fluid
  std::vector<char> surface_;   // Dirichlet p = 0
  std::vector<char> exposed_;   // free-surface test (surface_ plus exempted gas particles)
  std::vector<int> unknown_;    // PPE row of particle i, or -1
  std::vector<std::uint32_t> row_particle_;
  SparseMatrix A_;
  Eigen::VectorXd b_, x_;
  std::vector<Vec> dv_;
  // Projection: divergence matrix (PPE rows x D * fluid particles), 1/rho per velocity component, u*.
  Eigen::SparseMatrix<double, Eigen::RowMajor> div_;
  Eigen::VectorXd minv_, ustar_, density_rhs_;
  std::unique_ptr<LinearSolver> density_solver_;
  std::vector<int> vel_index_;
};

}  // namespace mpsfx::mps
