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

/// The solid guards, checked every `check_every` coupling steps and on the last one:
///  - non-finite position or velocity: stop;
///  - spring strain max |ℓ − ℓ0|/ℓ0 over the springs past limits::kSpringStrainStop: stop;
///  - energy: kinetic + elastic past limits::kEnergyGrowthFactor × (initial energy + the work
///    the external forces put in) + a round-off floor: stop. The work of each coupling step is
///    Σ_i F_i·(x_i(t+1) − x_i(t)) over the nodes that carry external forces (F is constant over
///    the substeps), exact for a constant force; only its positive part counts as input, so the
///    budget never shrinks (a shell damped by the fluid keeps its initial budget).
///
/// Cost: the strain and energy passes each cost about one spring-force evaluation, i.e. a
/// fraction 1/substeps of a coupling step, every check_every steps; the work costs O(force
/// nodes) per step (the interface nodes, which the step copies anyway).
class SolidGuards {
 public:
  static constexpr int kDefaultCheckEvery = 50;

  /// `solver` must outlive the guards. `force_nodes`: the nodes whose external force is set
  /// (the interface nodes; empty without fluid).
  SolidGuards(const LatticeSpringSolver& solver, std::vector<std::int64_t> force_nodes,
              int check_every = kDefaultCheckEvery);

  /// Takes the current state as the initial energy (after the initial state or a restart; a
  /// restarted run's budget starts from the restored state) and checks it.
  /// @throws lbmlsm::Error as after_step().
  void reset(std::int64_t step);
  /// Before advance(): remembers the positions of the force nodes (for the work).
  void before_step();
  /// After advance() of coupling step `step`: adds the work of the external forces, and runs the
  /// full check when `full` or step is a multiple of check_every.
  /// @throws lbmlsm::Error naming the quantity, the node(s), the step and the scene parameter.
  void after_step(std::int64_t step, bool full);
  /// Work done on the shell by forces the solver applies itself (e.g. a wall, Eqs. 18–19) in
  /// the step just taken; positive work is added to the energy input.
  void add_work(double work);

  const SolidGuardReading& last_reading() const { return reading_; }

 private:
  void check(std::int64_t step);

  const LatticeSpringSolver& solver_;
  std::vector<std::int64_t> force_nodes_;
  int check_every_;
  std::vector<double> before_;  // 3 per force node
  double energy_input_ = 0.0;
  double step_work_ = 0.0;
  SolidGuardReading reading_;
};

}  // namespace lbmlsm::solid
