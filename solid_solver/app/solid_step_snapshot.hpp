#pragma once
/// @file solid_step_snapshot.hpp
/// The solid's in-memory copy of its state at the start of a coupling step, for implicit
/// coupling (docs/protocol.md, "Sub-iterations"): the coupler may send the same step again
/// (SolidStep.iteration > 0) with other forces, and the solid must then compute it from exactly
/// the state it started from. Everything a step changes is kept: all node positions, velocities
/// and external forces, the LSM step count, the wall's per-node force (it carries the switch
/// state of Eq. 19) and the coupling steps taken, and the guards' work budget. Restoring goes
/// through LatticeSpringSolver::restore_state(), the checkpoint path that is bit-identical by
/// construction (Eq. 9 is a function of the positions), so a repeated step with the same forces
/// reproduces the first computation bit for bit (tests/solid/test_solid_step_snapshot.cpp).
///
/// Cost: one copy of 9 doubles per node per coupling step (save), and per repeat the copy back
/// plus one spring-force evaluation (about 1/substeps of an advance()).
#include <cstdint>
#include <vector>

#include "lbmlsm/solid/node_arrays.hpp"
#include "lbmlsm/solid/solid_guards.hpp"

namespace lbmlsm::solid {

class LatticeSpringSolver;

class SolidStepSnapshot {
 public:
  /// Keeps the state of `solver` and `guards` after `steps_done` coupling steps.
  void save(const LatticeSpringSolver& solver, const SolidGuards& guards, std::int64_t steps_done);
  /// Puts the saved state back. Requires a save() before.
  void restore(LatticeSpringSolver& solver, SolidGuards& guards) const;
  /// The coupling steps done when the state was saved.
  std::int64_t steps_done() const { return steps_done_; }
  bool empty() const { return !saved_; }

 private:
  bool saved_ = false;
  std::int64_t steps_done_ = 0;
  NodeArrays positions_, velocities_, external_forces_;
  long long lsm_steps_ = 0;
  std::vector<double> wall_forces_;
  SolidGuards::State guards_;
};

}  // namespace lbmlsm::solid
