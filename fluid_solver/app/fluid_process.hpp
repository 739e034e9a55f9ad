#pragma once
/// @file fluid_process.hpp
/// The fluid participant: the LBM fluid of a scene (paper Sec. II A) inside the shell, coupled
/// to the solid's interface nodes (Sec. II C) over the protocol of docs/protocol.md. This is the
/// only place where the fluid library (lbmlsm::fluid) meets the protocol library.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "lbmlsm/common/checkpoint_file.hpp"
#include "lbmlsm/common/participant.hpp"
#include "lbmlsm/fluid/fluid_lattice.hpp"
#include "lbmlsm/fluid/relaxation.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"
#include "lbmlsm/proto/coupling.pb.h"
#include "scene_box.hpp"  // scene_grid(): the lattice box of a scene

namespace lbmlsm {
class FieldSeriesFile;
}

namespace lbmlsm::fluid {

/// Verlet skin of the fluid process's ShellCoupling lists (lattice units). The lists are rebuilt
/// when an LSM node has moved more than skin/2; a larger skin means fewer rebuilds and longer
/// unions, but Eqs. (13)/(16) mostly run over the near and live lists, which do not depend on
/// it (docs/performance.md, "The Verlet skin").
inline constexpr double kDefaultVerletSkin = 1.0;

/// λ and λ_B of Eq. (7) for the scene's fluid; throws SceneFieldError when out of (−2, 0).
RelaxationParameters scene_relaxation(const proto::Scenario& scenario);

/// The plan of a fluid model without building it (for `lbmlsm check`).
proto::SolverPlan fluid_plan(const proto::Scenario& scenario);

/// A scene's fluid, built and initialised from the solid's interface nodes.
class FluidModel {
 public:
  /// verlet_skin: of the ShellCoupling's candidate lists (work only, never the results).
  FluidModel(const proto::Scenario& scenario, const proto::InterfaceNodes& interface,
             double verlet_skin = kDefaultVerletSkin);

  /// One coupling step (Fig. 2): reclassify, v_b (Eq. 13), stream + bounce-back (Eq. 12),
  /// collide, forces (Eqs. 14–16) into `forces` (3n).
  /// @throws lbmlsm::Error (check_inside_box()) if an interface LSM node is within one node of a
  ///         face of the box: the run stops at that step instead of wrapping the fluid around.
  /// With `moments`, also lattice().fluid_moments() of the state after the step into it, fused
  /// into the lattice step (FluidLattice::step_with_moments(), the same bits).
  void step(const double* positions, const double* velocities, double* forces,
            FluidMoments* moments = nullptr);
  /// The parts of the last step() in seconds (StepTiming.compute_parts): "classification"
  /// (input, coverage, creation/destruction, geometry, link lists), "eq13" (wall velocities),
  /// "lattice" (stream, bounce-back, collide; with the fused moments when step() was asked for
  /// them), "eq16" (force spreading).
  void add_compute_parts(proto::StepTiming* timing) const;

  /// The observables of the current state, from `moments` = lattice().fluid_moments() of it (read
  /// once per step and shared with the guards).
  proto::FluidObservables observables(const FluidMoments& moments) const;
  proto::FluidObservables observables() const { return observables(lattice_->fluid_moments()); }
  /// One snapshot for ParaView: density, velocity and node type on the whole lattice.
  void write_fields(std::int64_t step, FieldSeriesFile& file) const;
  proto::SolverPlan plan() const;
  FluidLattice& lattice() { return *lattice_; }
  /// What the last step's prepare_step() changed (the mass balance of the guards).
  const CouplingStepReport& last_report() const { return last_report_; }

  /// Writes the full state after coupling step `step` to `path` (docs/output.md,
  /// "Checkpoints"): the node types, the distributions of every fluid node, the lattice time,
  /// and the interface positions, velocities and forces of that step (3n each).
  void write_checkpoint(std::int64_t step, const std::string& path, const double* positions,
                        const double* velocities, const double* forces) const;
  /// Restores a state written by write_checkpoint() into a model freshly built from the same
  /// scene and interface. The geometry is reclassified from the checkpoint's interface
  /// positions and must reproduce the checkpoint's node types exactly (checked), then the
  /// distributions are overwritten. Returns the forces of the checkpointed step.
  /// @throws lbmlsm::Error naming the file for another scene, step, or a geometry mismatch.
  std::vector<double> restore_checkpoint(const std::string& path, std::int64_t step);

  /// The interface positions and velocities the current state was built from at set-up: the
  /// solid's initial state, or the checkpoint's after restore_checkpoint() (3n each). The
  /// start of the first step of an implicit run (FluidStepSnapshot).
  const std::vector<double>& setup_positions() const { return setup_positions_; }
  const std::vector<double>& setup_velocities() const { return setup_velocities_; }

 private:
  friend class FluidStepSnapshot;  // saves and restores the state a step changes
  proto::Scenario scenario_;
  Eigen::Vector3d center_;
  std::unique_ptr<FluidLattice> lattice_;
  std::unique_ptr<ShellCoupling> coupling_;
  CouplingStepReport last_report_;
  double seconds_lattice_ = 0, seconds_eq16_ = 0;  // of the last step()
  Eigen::Vector3d last_force_ = Eigen::Vector3d::Zero();
  /// The links' midpoints, copied from boundary_links() at lattice geometry version
  /// midpoints_version_ (observables(): 24 B per link to read instead of the 96 B link).
  mutable std::vector<Eigen::Vector3d> link_midpoints_;
  mutable std::uint64_t midpoints_version_ = ~std::uint64_t{0};
  /// Refuses a checkpoint written in another fluid box (its "fluid/box": origin, nx, ny, nz),
  /// naming both boxes and the --set fragment that keeps the checkpoint's.
  void check_box(const CheckpointFile& file, const std::string& path) const;
  /// Mean interface position (index order).
  Eigen::Vector3d centroid(const double* positions) const;
  /// Whether every position lies inside the box with check_inside_box()'s margin (vectorised).
  bool inside_box(const double* positions) const;
  /// After a step: last_force_ = Σ forces, and track_center() of centroid(positions), in one
  /// pass (the same sums as centroid() and restore_checkpoint()).
  void sum_interface(const double* positions, const double* forces);
  /// center_node_ follows the capsule by whole nodes (−1 once outside the box).
  void track_center(const double* positions);
  void track_center(const Eigen::Vector3d& centroid);

  std::vector<std::int64_t> node_ids_;  ///< LSM node ids of the interface nodes (messages)
  Eigen::Vector3d initial_centroid_ = Eigen::Vector3d::Zero();
  std::vector<double> initial_positions_;  ///< 3n, t = 0 (restart: the path to the checkpoint)
  std::vector<double> setup_positions_, setup_velocities_;  ///< see setup_positions()
  std::int64_t steps_done_ = 0;  ///< coupling steps done (the step number of the last step())
  Index start_center_node_ = 0;  ///< the lattice node nearest the shell centre at t = 0
  Index center_node_ = 0;        ///< the node whose density is center_density
  /// C moved with the interface nodes' centroid: the centre of mean_link_radius.
  Eigen::Vector3d current_center_ = Eigen::Vector3d::Zero();
};

/// The Hello capabilities of fluid_solver (docs/protocol.md, Capabilities).
const std::vector<std::string>& fluid_capabilities();

/// Runs the participant loop against the coupler at `endpoint`; returns the exit code.
int run_fluid_participant(const CouplerAddress& coupler, double connect_timeout_seconds,
                          double verlet_skin = kDefaultVerletSkin);

}  // namespace lbmlsm::fluid
