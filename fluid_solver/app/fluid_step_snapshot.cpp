#include "fluid_step_snapshot.hpp"

#include "lbmlsm/common/check.hpp"

namespace lbmlsm::fluid {

void FluidStepSnapshot::save(const FluidModel& model, const FluidGuards& guards, std::int64_t steps_done,
                             const double* positions, const double* velocities) {
  const FluidLattice& lattice = *model.lattice_;
  const auto n3 = static_cast<std::size_t>(3 * model.coupling_->interface_node_count());
  positions_.assign(positions, positions + n3);
  velocities_.assign(velocities, velocities + n3);
  node_types_ = lattice.node_types();
  distributions_.resize(19 * static_cast<std::size_t>(lattice.fluid_node_count()));
  std::size_t k = 0;
  for (std::size_t node = 0; node < node_types_.size(); ++node) {
    if (node_types_[node] != NodeType::FLUID) continue;
    lattice.get_distributions(static_cast<Index>(node), distributions_.data() + 19 * k);
    ++k;
  }
  lattice_time_ = lattice.time();
  report_ = model.last_report_;
  last_force_ = model.last_force_;
  model_steps_done_ = model.steps_done_;
  center_node_ = model.center_node_;
  current_center_ = model.current_center_;
  guards_ = guards.state();
  steps_done_ = steps_done;
  saved_ = true;
}

void FluidStepSnapshot::restore(FluidModel& model, FluidGuards& guards) const {
  LBMLSM_ASSERT(saved_);
  FluidLattice& lattice = *model.lattice_;
  // The geometry from the positions the step started from (as restore_checkpoint() does); the
  // interface moves far less than half a node within a step, so one move suffices.
  model.coupling_->prepare_step(positions_.data(), velocities_.data());
  const auto& now = lattice.node_types();
  for (std::size_t node = 0; node < now.size(); ++node) {
    LBMLSM_CHECK(now[node] == node_types_[node],
                 "implicit coupling: cannot restore the start of step "
                     << steps_done_ + 1 << ": lattice node " << node << " is " << static_cast<int>(now[node])
                     << " after reclassification but was " << static_cast<int>(node_types_[node])
                     << " at the step start");
  }
  lattice.restore_time(lattice_time_);
  std::size_t k = 0;
  for (std::size_t node = 0; node < now.size(); ++node) {
    if (now[node] != NodeType::FLUID) continue;
    lattice.set_distributions(static_cast<Index>(node), distributions_.data() + 19 * k);
    ++k;
  }
  model.last_report_ = report_;
  model.last_force_ = last_force_;
  model.steps_done_ = model_steps_done_;
  model.center_node_ = center_node_;
  model.current_center_ = current_center_;
  guards.restore(guards_);
}

}  // namespace lbmlsm::fluid
