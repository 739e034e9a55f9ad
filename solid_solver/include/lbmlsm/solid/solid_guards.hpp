#pragma once
/// @file solid_guards.hpp
/// Run-time guards of the lattice spring shell (docs/stability.md): a run that goes unstable
/// stops at the step where a guard sees it, naming the quantity, the node and the scene
/// parameter to change — never silent NaNs.
#include <cstdint>
#include <vector>

#include "lbmlsm/solid/lattice_spring_solver.hpp"

namespace lbmlsm::solid {

/// What the last full check measured (for tests and reports).
struct SolidGuardReading {
  std::int64_t step = -1;
  double max_strain = 0.0;       ///< max |ℓ − ℓ0|/ℓ0 over the springs
  std::int64_t strain_node = -1, strain_neighbour = -1;
  double energy = 0.0;           ///< kinetic + elastic (Eq. 8)
  double energy_input = 0.0;     ///< initial energy + positive work of the external forces
  std::int64_t fastest_node = -1;  ///< the node with the largest |v|
};

/// The solid guards:
///  - every coupling step, on the force nodes (the interface nodes, fused into the copy of the
///    fluid forces, load_forces()): a non-finite position or velocity, and the wall speed
///    |v_i|/c_f past limits::kMachStop (the fluid next to a wall moving that fast is past its
///    Mach limit; a light shell's added-mass instability shows up here within a few steps);
///  - every `check_every` coupling steps and on the last one, over all nodes: non-finite state;
///    spring strain max |ℓ − ℓ0|/ℓ0 past limits::kSpringStrainStop; energy: kinetic + elastic
///    past limits::kEnergyGrowthFactor × (initial energy + the work the external forces put in)
///    + a round-off floor. The work of a coupling step is Σ_i F_i·(x_i(t+1) − x_i(t)) (F is
///    constant over the substeps, so this is exact), accumulated from the dot products F·x that
///    load_forces() forms while it copies the forces; only its positive part counts as input,
///    so the budget never shrinks (a shell damped by the fluid keeps its initial budget).
///
/// Cost (measured, docs/stability.md): the per-step part adds a few flops per interface node to
/// a loop that runs anyway; the full check is about half an advance() of 4 substeps, once per
/// check_every steps.
class SolidGuards {
 public:
  static constexpr int kDefaultCheckEvery = 100;

  /// `solver` must outlive the guards. `force_nodes`: the nodes whose external force the
  /// fluid sets (the interface nodes; empty without fluid), in the order of the force array.
  SolidGuards(const LatticeSpringSolver& solver, std::vector<std::int64_t> force_nodes,
              int check_every = kDefaultCheckEvery);

  /// Takes the current state as the initial energy (after the initial state or a restart; a
  /// restarted run's budget starts from the restored state) and checks it.
  /// @throws lbmlsm::Error as after_step().
  void reset(std::int64_t step);
  /// Before advance() of coupling step `step`: copies the 3n `forces` (node-major, in the order
  /// of force_nodes) into `external`, accumulating the work of the previous step and checking
  /// the force nodes' state (finite, wall speed below the Mach limit).
  /// @throws lbmlsm::Error naming the quantity, the node, the step and the scene parameter.
  void load_forces(std::int64_t step, const double* forces, NodeArrays& external);
  /// After advance() of coupling step `step`: the full check when `full` or step is a multiple
  /// of check_every.
  /// @throws lbmlsm::Error naming the quantity, the node(s), the step and the scene parameter.
  void after_step(std::int64_t step, bool full);
  /// Work done on the shell by forces the solver applies itself (e.g. a wall, Eqs. 18–19) in
  /// the step just taken; positive work is added to the energy input.
  void add_work(double work);

  const SolidGuardReading& last_reading() const { return reading_; }

  /// What the guards accumulate from step to step (the work budget and the F·x sum of the step
  /// in progress). Implicit coupling saves it at a step's start and restores it before the step
  /// is computed again, so a repeated step is budgeted once (solid_step_snapshot.hpp).
  struct State {
    double force_dot_start = 0.0, energy_input = 0.0, step_work = 0.0;
    SolidGuardReading reading;
  };
  State state() const { return {force_dot_start_, energy_input_, step_work_, reading_}; }
  void restore(const State& s) {
    force_dot_start_ = s.force_dot_start, energy_input_ = s.energy_input, step_work_ = s.step_work;
    reading_ = s.reading;
  }

 private:
  void check(std::int64_t step);
  /// Σ F·x over the force nodes with the current external forces and positions.
  double force_dot_positions() const;

  const LatticeSpringSolver& solver_;
  std::vector<std::int64_t> force_nodes_;
  int check_every_;
  /// Σ F·x over the force nodes with the forces of the step in progress and the positions at
  /// its start (the work of that step is Σ F·x at its end minus this).
  double force_dot_start_ = 0.0;
  double energy_input_ = 0.0;
  double step_work_ = 0.0;
  SolidGuardReading reading_;
  // Scratch of load_forces(): the per-node F·x terms and the blocks' speed readings.
  struct BlockSpeed {
    double max_v2 = 0.0;
    std::size_t fastest = 0;
    bool finite = true;
  };
  std::vector<double> terms_old_, terms_new_;
  std::vector<BlockSpeed> speeds_;
};

}  // namespace lbmlsm::solid
