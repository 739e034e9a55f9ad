// CoSimulation: one coupling step of the paper's explicit scheme (Fig. 2):
//   SolidStep(forces of step n−1) → SolidState(n) → FluidStep(state n) → FluidForces(n),
// each reply checked (step, iteration, sizes, NaN) before it is forwarded. The implicit scheme
// (co_simulation_implicit.cpp) iterates the same two exchanges.
#include "co_simulation.hpp"
#include "co_simulation_peer.hpp"
#include "lbmlsm/common/stopwatch.hpp"
#include "lbmlsm/common/wire_checks.hpp"

namespace lbmlsm::coupler {

std::chrono::milliseconds CoSimulation::reply_timeout() const {
  // A hung participant whose I/O thread still answers heartbeats (a deadlock, an endless
  // loop) is caught by the step timeout; "auto" (< 0) allows 20 times the slowest reply so far,
  // at least kMinimumAutoStepTimeout seconds.
  const double timeout_seconds =
      options_.step_timeout_seconds >= 0
          ? options_.step_timeout_seconds
          : std::max(kMinimumAutoStepTimeout, 20.0 * slowest_reply_seconds_);
  return seconds_to_ms(timeout_seconds);
}

CouplingMessage CoSimulation::exchange_solid(std::int64_t step, int iteration, ArrayFrame forces,
                                             bool forces_checked, bool want_observables, bool checkpoint) {
  // 1. LSM iteration (Fig. 2): elastic + fluid forces, velocity Verlet.
  CouplingMessage request;
  proto::SolidStep* solid_step = request.envelope.mutable_solid_step();
  solid_step->set_step(step);
  solid_step->set_iteration(iteration);
  solid_step->set_want_observables(want_observables);
  solid_step->set_arrays_checked(forces_checked);
  request.arrays.push_back(std::move(forces));
  if (checkpoint) solid_step->set_checkpoint_file(participant_checkpoint(step, "solid"));
  const proto::SolidStep sent_solid_step = *solid_step;  // header only, for the trace
  CouplingMessage state_message =
      solid_->request(std::move(request), proto::Envelope::kSolidState, reply_timeout(), slowest_reply_seconds_);
  const proto::SolidState& state = state_message.envelope.solid_state();
  LBMLSM_CHECK(state.step() == step, "protocol error: solid answered step " << state.step()
                                                                           << " to a request for step " << step);
  LBMLSM_CHECK(state.iteration() == iteration, "protocol error: solid answered iteration "
                                                   << state.iteration() << " of step " << step
                                                   << " to a request for iteration " << iteration);
  solid_->add_timing(state.timing());
  if (trace_) {
    Stopwatch recording;
    trace_->record_solid(step, sent_solid_step, state, state_message.arrays[0], state_message.arrays[1],
                         solid_->coupler_wait_seconds);
    record_seconds_ += recording.seconds();
  }
  if (fluid_) {
    Stopwatch checking;
    check_solid_arrays(state_message.arrays[0], state_message.arrays[1], step, solid_->ready.interface(),
                       solid_->process);
    check_seconds_ += checking.seconds();
  }
  return state_message;
}

CouplingMessage CoSimulation::exchange_fluid(std::int64_t step, int iteration, ArrayFrame positions,
                                             ArrayFrame velocities, bool want_observables, bool checkpoint) {
  // 2. LBM iteration with the new boundary: reclassify, bounce-back, stream, collide.
  CouplingMessage fluid_request;
  proto::FluidStep* fluid_step = fluid_request.envelope.mutable_fluid_step();
  fluid_step->set_step(step);
  fluid_step->set_iteration(iteration);
  fluid_step->set_want_observables(want_observables);
  // check_solid_arrays has read these very values in exchange_solid (a fluid is present).
  fluid_step->set_arrays_checked(true);
  if (checkpoint) fluid_step->set_checkpoint_file(participant_checkpoint(step, "fluid"));
  const proto::FluidStep sent_fluid_step = *fluid_step;
  fluid_request.arrays.push_back(std::move(positions));
  fluid_request.arrays.push_back(std::move(velocities));
  CouplingMessage forces_message = fluid_->request(std::move(fluid_request), proto::Envelope::kFluidForces,
                                                   reply_timeout(), slowest_reply_seconds_);
  const proto::FluidForces& forces = forces_message.envelope.fluid_forces();
  LBMLSM_CHECK(forces.iteration() == iteration,
               "protocol error: fluid answered iteration " << forces.iteration() << " of step " << forces.step()
                                                           << " to a request for iteration " << iteration);
  Stopwatch checking;
  check_fluid_forces(forces, forces_message.arrays[0], step, solid_->ready.interface(), fluid_->process);
  check_seconds_ += checking.seconds();
  fluid_->add_timing(forces.timing());
  if (trace_) {
    Stopwatch recording;
    trace_->record_fluid(step, sent_fluid_step, forces, forces_message.arrays[0], fluid_->coupler_wait_seconds);
    record_seconds_ += recording.seconds();
  }
  return forces_message;
}

void CoSimulation::record_step_observables(std::int64_t step, const proto::SolidState& state,
                                           const proto::FluidForces* forces) {
  check_finite_message(state.observables(), solid_->process, step, "observables");
  if (forces) check_finite_message(forces->observables(), fluid_->process, step, "observables");
  record_observables(step, state.observables(), forces ? &forces->observables() : nullptr);
}

void CoSimulation::advance(std::int64_t step, bool want_observables, bool checkpoint) {
  if (acceleration_) {
    advance_implicit(step, want_observables, checkpoint);
    return;
  }
  // The paper's explicit scheme (Fig. 2). The forces of step n − 1 go to the solid as the
  // frame the fluid sent (moved, not copied).
  CouplingMessage state_message =
      exchange_solid(step, 0, fluid_ ? std::move(forces_) : ArrayFrame(), forces_checked_, want_observables,
                     checkpoint);
  CouplingMessage forces_message;
  if (fluid_) {
    // The solid's frames, forwarded as they came (no parsing, no re-serialising).
    forces_message = exchange_fluid(step, 0, std::move(state_message.arrays[0]), std::move(state_message.arrays[1]),
                                    want_observables, checkpoint);
    // 3. Forces on the interface nodes go to the next LSM iteration.
    forces_ = std::move(forces_message.arrays[0]);
    forces_checked_ = true;  // by check_fluid_forces in exchange_fluid
  }
  if (want_observables)
    record_step_observables(step, state_message.envelope.solid_state(),
                            fluid_ ? &forces_message.envelope.fluid_forces() : nullptr);
}

}  // namespace lbmlsm::coupler
