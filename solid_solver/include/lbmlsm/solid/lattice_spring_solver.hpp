#pragma once
/// @file lattice_spring_solver.hpp
/// Time integration of the lattice spring model, paper Sec. II B: Newton's equation (10) for
/// every node, integrated with velocity Verlet, Eq. (11), under the spring forces of Eq. (9) plus
/// external forces (from the fluid, Eq. (16), or from a wall, Eqs. (18)–(19)).
#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

#include "lbmlsm/solid/node_arrays.hpp"
#include "lbmlsm/solid/spring_network.hpp"
#include "lbmlsm/solid/wall_force.hpp"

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
  // With a wall (zero without):
  long long contact_nodes = 0;  ///< nodes with r_x < WallForce::contact_limit()
  double wall_force = 0.0;      ///< Σ F_x,wall over the nodes (the last evaluation)
  double wall_energy = 0.0;     ///< Σ W (WallForce::energy; ADHESIVE: repulsive core)
  int substeps = 0;             ///< LSM steps of the last coupling step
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
  /// Sets every node's velocity to v (with an ADHESIVE wall the wall force is re-evaluated with
  /// it: at a set state the switch of Eq. 19 reads v itself).
  void set_uniform_velocity(const Eigen::Vector3d& v);

  /// Adds a wall (Eqs. 18–19), evaluated at every velocity-Verlet step on the nodes near it.
  /// omega_max_springs is the springs' ω_max (StabilityReport::omega_max). With
  /// adaptive_substeps, each coupling step takes the smallest substep count (≥ substeps()) with
  /// √(ω_springs² + κ_max/M) Δt ≤ 1.5, where κ_max is the largest wall curvature U'' the nodes
  /// can reach within the step (see advance()); otherwise substeps() stays fixed. The wall
  /// force is evaluated now at the current positions, with the current velocities.
  void set_wall(const WallForce& wall, double omega_max_springs, bool adaptive_substeps);
  /// The wall, if any.
  const std::optional<WallForce>& wall() const { return wall_; }
  /// True if set_wall() chose adaptive substeps.
  bool adaptive_substeps() const { return adaptive_; }
  /// Wall force F_x per node (node_count() entries with a wall, empty without): its value at
  /// the current positions, from the half-step velocity that led there.
  const std::vector<double>& wall_forces() const { return wall_force_x_; }
  /// Restart with a wall: the checkpointed wall forces (they carry Eq. 19's switch state, which
  /// the full-step velocities do not) and the coupling steps taken. Call after restore_state().
  void restore_wall_forces(const std::vector<double>& wall_forces, long long coupling_steps);
  /// External force per node (fluid, Eq. (16), or wall), zero by default. Write it before
  /// advance(); it is held constant over the substeps of that coupling step. Must keep
  /// node_count() entries.
  NodeArrays& external_forces() { return external_forces_; }
  /// Read-only access to the external forces.
  const NodeArrays& external_forces() const { return external_forces_; }

  /// One coupling step: `substeps` velocity-Verlet steps, Eq. (11), of Δt = time_step(), with
  /// accelerations (spring + external [+ wall])/M. The accelerations at the start are refreshed
  /// with the current external forces, so a force written since the last step acts from its
  /// first kick.
  ///
  /// With a wall: the wall is evaluated on the node planes whose minimum r_x is below
  /// cutoff + 1 Δx (nodes move far less than Δx per coupling step; checked after the step).
  /// Adaptive substeps are chosen from the current state (a deterministic function of it, so a
  /// restart recomputes the same count). After the step a guard throws lbmlsm::Error, naming the
  /// node, its position, the wall and the substeps to use, if a node crossed an ADHESIVE wall
  /// (r_x ≤ r_x,w), if the stiffness bound √(ω_springs² + U''/M) Δt reached 2 (velocity Verlet's
  /// limit) or a position or velocity near the wall is not finite; the state is then invalid.
  ///
  /// With `elastic_energy`, the last LSM step also keeps each node's Eq. (8) energy from the
  /// bond lengths of its force evaluation (SpringNetwork::velocity_verlet), so that
  /// elastic_energy() and observables() of the state this step ends in need no pass over the
  /// bonds of their own; their values are bit for bit the same either way. With
  /// gathered_positions and gathered_velocities (3 gathered_nodes().size() values each), the
  /// final r and v of the gathered nodes are written there node-major, by the same sweep.
  void advance(bool elastic_energy = false, double* gathered_positions = nullptr,
               double* gathered_velocities = nullptr);
  /// The nodes advance() gathers (e.g. the coupling interface): increasing node indices.
  /// Throws lbmlsm::Error otherwise.
  void set_gathered_nodes(std::vector<std::int64_t> ids);
  const std::vector<std::int64_t>& gathered_nodes() const { return gathered_; }

  const NodeArrays& positions() const { return positions_; }          ///< r_i(t)
  const NodeArrays& velocities() const { return velocities_; }        ///< v_i(t)
  /// a_i(t) = (spring + external [+ wall])/M from the cached spring forces and the current
  /// external (and wall) forces. The plane sweep does not store it in advance() (nothing in a
  /// step reads it); it is computed here on the first call after a step, with the expressions
  /// of the step's kicks, so it has their bits.
  const NodeArrays& accelerations() const;
  /// Spring forces, Eq. (9), at the current positions.
  const NodeArrays& spring_forces() const { return spring_forces_; }
  const SpringNetwork& network() const { return network_; }  ///< the spring network
  int substeps() const { return substeps_; }                 ///< LSM steps per coupling step
  double coupling_time_step() const { return coupling_time_step_; }  ///< one advance()
  double time_step() const { return time_step_; }  ///< the LSM (velocity Verlet) Δt
  /// Simulated time: coupling steps taken × coupling_time_step() (from the LSM steps when the
  /// substep count is fixed).
  double time() const {
    return wall_ && adaptive_ ? static_cast<double>(coupling_steps_) * coupling_time_step_
                              : static_cast<double>(lsm_steps_) * time_step_;
  }
  /// LSM (velocity Verlet) steps taken since the start of the run.
  long long lsm_steps() const { return lsm_steps_; }

  /// Σ ½ M v_i².
  double kinetic_energy() const;
  /// Eq. (8) at the current positions.
  double elastic_energy() const;
  /// Observables of Sec. III A about reference centre C (the shell centre).
  SolidObservables observables(const Eigen::Vector3d& reference_center) const;

 private:
  void refresh_accelerations() const;  // a = (F_spring + F_external [+ F_wall])/M, cached forces
  void check_external_forces() const;
  void evaluate_wall_forces();   // F_wall at the current positions and velocities, all nodes
  void mark_planes_near_wall();  // plane_near_ from plane_min_x_
  int adaptive_wall_substeps() const;
  void check_wall_guard() const;
  /// Upper bound (Weyl) on ω_max² of springs + wall for a node with wall curvature κ.
  double omega_squared_with_wall(double curvature) const;

  SpringNetwork network_;
  int substeps_;
  double coupling_time_step_;
  double time_step_;
  long long lsm_steps_ = 0;
  long long coupling_steps_ = 0;
  // The wall (paper Eqs. 18–19); empty arrays without one.
  std::optional<WallForce> wall_;
  double omega_springs_ = 0.0;
  bool adaptive_ = false;
  int base_substeps_ = 1;
  std::vector<double> wall_force_x_;
  std::vector<std::uint8_t> plane_near_;
  std::vector<double> plane_min_x_;
  NodeArrays positions_, velocities_, external_forces_, spring_forces_;
  mutable NodeArrays accelerations_;  // valid if accelerations_valid_ (accelerations())
  mutable bool accelerations_valid_ = false;
  // Each node's Eq. (8) energy at the current positions, if node_energy_valid_ (advance(true));
  // every other change of the positions clears the flag.
  std::vector<double> node_energy_;
  bool node_energy_valid_ = false;
  // With node_energy_valid_: the observables' first block sums from the same sweep
  // (StepOutputs::node_block_sums; block_done_[b] = 0: block b is formed by observables()).
  std::vector<double> block_sums_;
  std::vector<std::uint8_t> block_done_;
  std::vector<std::int64_t> gathered_;
  std::vector<std::size_t> gathered_plane_first_;  // SpringNetwork::plane_ranges(gathered_)
  // |X_i − C| of the reference positions about reference_radius_center_ (observables(); a
  // function of the reference state alone, kept so that a step computes one square root per
  // node instead of two).
  mutable std::vector<double> reference_radius_;
  mutable Eigen::Vector3d reference_radius_center_ = Eigen::Vector3d::Constant(std::nan(""));
};

}  // namespace lbmlsm::solid
