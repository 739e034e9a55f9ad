#pragma once
/// @file lattice_spring_solver.hpp
/// Time integration of the lattice spring model, paper Sec. II B: Newton's equation (10) for
/// every node, integrated with velocity Verlet, Eq. (11), under the spring forces of Eq. (9) plus
/// external forces (from the fluid, Eq. (16), or from a wall, Eqs. (18)–(19)).
#include <Eigen/Core>

#include "lbmlsm/solid/node_arrays.hpp"
#include "lbmlsm/solid/spring_network.hpp"

namespace lbmlsm::solid {

/// Shell observables of paper Sec. III A (Fig. 5 plots the mean radial displacement).
struct SolidObservables {
  /// Mean over nodes of |x_i − c| − |X_i − C|: c = current centre of mass, X_i the reference
  /// positions, C the reference centre passed to observables().
  double mean_radial_displacement;
  Eigen::Vector3d mean_velocity;   ///< (1/N) Σ v_i
  Eigen::Vector3d center_of_mass;  ///< c = (1/N) Σ x_i (all nodes have the same mass)
  double kinetic_energy;           ///< Σ ½ M v_i²
  double elastic_energy;           ///< Eq. (8), each spring once
};

/// Owns a SpringNetwork and its dynamical state (positions, velocities, accelerations, external
/// forces; all NodeArrays) and advances it by coupling steps of `substeps` velocity-Verlet steps.
///
/// The solver does not check the time step; call check_stability() (time_step_stability.hpp)
/// first. All loops are OpenMP `parallel for schedule(static)` over nodes with per-node work
/// only; reductions use fixed blocks, so results do not depend on the thread count.
class LatticeSpringSolver {
 public:
  /// Takes ownership of network; the state starts at rest in the reference configuration with
  /// zero external forces. One coupling step (advance()) is `substeps` (≥ 1) velocity-Verlet
  /// steps of Δt = coupling_time_step / substeps. Throws lbmlsm::Error for substeps < 1 or
  /// coupling_time_step ≤ 0.
  LatticeSpringSolver(SpringNetwork network, int substeps, double coupling_time_step = 1.0);

  /// Sets positions and velocities (node_count() each) and recomputes the accelerations
  /// a = (F_spring + F_external)/M.
  void set_state(const NodeArrays& positions, const NodeArrays& velocities);
  /// Restart from a checkpoint: positions, velocities and external forces (node_count() each)
  /// and the number of LSM steps taken. Accelerations are recomputed, exactly as the cached
  /// ones of the run that wrote the state (Eq. 9 is a function of the positions alone), so the
  /// continued run is bit-identical to the uninterrupted one.
  void restore_state(const NodeArrays& positions, const NodeArrays& velocities,
                     const NodeArrays& external_forces, long long lsm_steps);
  /// Sets x_i = C + (1 + ε)(X_i − C) from the reference positions X_i (the paper's initial
  /// radial expansion, Sec. III A); velocities are unchanged, accelerations recomputed.
  void apply_radial_strain(const Eigen::Vector3d& center, double strain);
  /// Sets every node's velocity to v (accelerations do not depend on velocity).
  void set_uniform_velocity(const Eigen::Vector3d& v);
  /// External force per node (fluid, Eq. (16), or wall), zero by default. Write it before
  /// advance(); it is held constant over the substeps of that coupling step. Must keep
  /// node_count() entries.
  NodeArrays& external_forces() { return external_forces_; }
  /// Read-only access to the external forces.
  const NodeArrays& external_forces() const { return external_forces_; }

  /// One coupling step: `substeps` velocity-Verlet steps, Eq. (11), of Δt = time_step(), with
  /// accelerations (spring + external)/M. The accelerations at the start are refreshed with the
  /// current external forces, so a force written since the last step acts from its first kick.
  void advance();

  const NodeArrays& positions() const { return positions_; }          ///< r_i(t)
  const NodeArrays& velocities() const { return velocities_; }        ///< v_i(t)
  const NodeArrays& accelerations() const { return accelerations_; }  ///< a_i(t)
  /// Spring forces, Eq. (9), at the current positions.
  const NodeArrays& spring_forces() const { return spring_forces_; }
  const SpringNetwork& network() const { return network_; }  ///< the spring network
  int substeps() const { return substeps_; }                 ///< LSM steps per coupling step
  double coupling_time_step() const { return coupling_time_step_; }  ///< one advance()
  double time_step() const { return time_step_; }  ///< the LSM (velocity Verlet) Δt
  /// Simulated time: number of LSM steps taken × time_step().
  double time() const { return static_cast<double>(lsm_steps_) * time_step_; }
  /// LSM (velocity Verlet) steps taken since the start of the run.
  long long lsm_steps() const { return lsm_steps_; }

  /// Σ ½ M v_i².
  double kinetic_energy() const;
  /// Eq. (8) at the current positions.
  double elastic_energy() const;
  /// Observables of Sec. III A about reference centre C (the shell centre).
  SolidObservables observables(const Eigen::Vector3d& reference_center) const;

 private:
  void refresh_accelerations();  // a = (F_spring + F_external)/M from the cached spring forces
  void check_external_forces() const;

  SpringNetwork network_;
  int substeps_;
  double coupling_time_step_;
  double time_step_;
  long long lsm_steps_ = 0;
  NodeArrays positions_, velocities_, accelerations_, external_forces_, spring_forces_;
};

}  // namespace lbmlsm::solid
