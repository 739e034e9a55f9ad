#pragma once
/// @file fluid_step_snapshot.hpp
/// The fluid's in-memory copy of its state at the start of a coupling step, for implicit
/// coupling (docs/protocol.md, "Sub-iterations"): the coupler may send the same step again
/// (FluidStep.iteration > 0) with other interface positions, and the fluid must then compute it
/// from exactly the state it started from.
///
/// What a step changes, and how it comes back:
///  - node types, boundary links and their segments, the coupling's coverage counts, cell and
///    candidate lists: all are functions of the interface positions (Sec. II C; the link lists
///    are rebuilt in canonical order, fluid_lattice.cpp), so they are recomputed by
///    reclassifying from the positions (and velocities, Eq. 13) the step started from,
///    ShellCoupling::prepare_step() — the path a restart from a checkpoint takes, which is
///    bit-identical. The node types are then checked against the saved ones (a mismatch would
///    be a defect, and stops the run naming the node).
///  - the distributions of every fluid node and the lattice time (the AA pattern's parity):
///    copied out at save() and written back after the reclassification.
///  - the step report, the forces' sum, the centre node, the steps done and the guards' mass
///    balance (FluidGuards::State).
/// A repeated step with the same positions therefore reproduces the first computation bit for
/// bit (tests/fluid/test_fluid_step_snapshot.cpp).
///
/// Cost: save() reads 19 doubles per fluid node (about a third of a lattice step's memory
/// traffic); restore() is one reclassification plus the write-back.
#include <cstdint>
#include <vector>

#include "fluid_process.hpp"
#include "lbmlsm/fluid/fluid_guards.hpp"

namespace lbmlsm::fluid {

class FluidStepSnapshot {
 public:
  /// Keeps the state of `model` and `guards` after `steps_done` coupling steps; `positions` and
  /// `velocities` (3n each) are the interface state that state was computed from (the request
  /// of step steps_done, or FluidModel::setup_positions() before the first step).
  void save(const FluidModel& model, const FluidGuards& guards, std::int64_t steps_done,
            const double* positions, const double* velocities);
  /// Puts the saved state back. Requires a save() before.
  /// @throws lbmlsm::Error if the reclassified node types differ from the saved ones.
  void restore(FluidModel& model, FluidGuards& guards) const;
  std::int64_t steps_done() const { return steps_done_; }

 private:
  bool saved_ = false;
  std::int64_t steps_done_ = 0;
  std::vector<double> positions_, velocities_;
  std::vector<NodeType> node_types_;
  std::vector<double> distributions_;  // 19 per fluid node, in node order
  std::int64_t lattice_time_ = 0;
  CouplingStepReport report_;
  Eigen::Vector3d last_force_ = Eigen::Vector3d::Zero();
  std::int64_t model_steps_done_ = 0;
  Index center_node_ = 0;
  Eigen::Vector3d current_center_ = Eigen::Vector3d::Zero();
  FluidGuards::State guards_;
};

}  // namespace lbmlsm::fluid
