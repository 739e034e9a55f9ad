#include "solid_step_snapshot.hpp"

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/solid/lattice_spring_solver.hpp"

namespace lbmlsm::solid {

void SolidStepSnapshot::save(const LatticeSpringSolver& solver, const SolidGuards& guards,
                             std::int64_t steps_done) {
  positions_ = solver.positions();
  velocities_ = solver.velocities();
  external_forces_ = solver.external_forces();
  lsm_steps_ = solver.lsm_steps();
  wall_forces_ = solver.wall_forces();
  guards_ = guards.state();
  steps_done_ = steps_done;
  saved_ = true;
}

void SolidStepSnapshot::restore(LatticeSpringSolver& solver, SolidGuards& guards) const {
  LBMLSM_ASSERT(saved_);
  solver.restore_state(positions_, velocities_, external_forces_, lsm_steps_);
  // With a wall: the coupling steps taken equal the steps done (the solver counts one per
  // advance(), from the restart step on a restart, as the checkpoint records it).
  if (solver.wall()) solver.restore_wall_forces(wall_forces_, steps_done_);
  guards.restore(guards_);
}

}  // namespace lbmlsm::solid
