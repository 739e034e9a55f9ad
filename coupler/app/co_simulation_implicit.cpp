// CoSimulation::advance_implicit: the sub-iterations of implicit coupling (coupling.implicit;
// docs/protocol.md, "Sub-iterations"). Kept apart from the explicit step loop of
// co_simulation.cpp, which it shares only through exchange_solid()/exchange_fluid().
#include <cstdio>
#include <vector>

#include "co_simulation.hpp"
#include "lbmlsm/common/check.hpp"

namespace lbmlsm::coupler {

void CoSimulation::advance_implicit(std::int64_t step, bool want_observables, bool checkpoint) {
  const proto::ImplicitCoupling& settings = scene_.scenario().coupling().implicit();
  const std::size_t n = forces_.size();
  // F~_0: the output of the last step's accepted iteration (what the explicit scheme would
  // use), zeros before the first step.
  std::vector<double> input(forces_.begin(), forces_.end()), next(n);
  CouplingMessage state_message, forces_message;
  int iteration = 0;
  double residual = 0;
  bool converged = false;
  for (;; ++iteration) {
    // Iteration k: solid from F~_k, fluid from the solid's new interface state; both restart
    // from their state at the step start when k > 0. Observables and the checkpoint are asked
    // of every iteration: only the participants' last answer (the accepted iteration) counts,
    // and which one that is is known only afterwards.
    // The relaxed forces are the acceleration's own values, not a checked reply: the solid
    // checks them itself (arrays_checked false).
    state_message =
        exchange_solid(step, iteration, ArrayFrame(input.data(), n), false, want_observables, checkpoint);
    forces_message = exchange_fluid(step, iteration, std::move(state_message.arrays[0]),
                                    std::move(state_message.arrays[1]), want_observables, checkpoint);
    const double* output = forces_message.arrays[0].data();
    residual = acceleration::relative_residual(input.data(), output, n);
    converged = residual <= settings.tolerance();
    if (converged || iteration + 1 >= settings.max_iterations()) break;
    acceleration_->next_input(iteration, input.data(), output, next.data(), n);
    input.swap(next);
  }
  acceleration_->end_step(iteration, input.data(), forces_message.arrays[0].data(), n);
  implicit_statistics_.add_step(step, iteration + 1, residual, converged);
  if (!converged) {
    // A step at max_iterations is still the best iterate the acceleration found (better than
    // the explicit scheme's single pass, which is iteration 0); the run goes on unless the
    // scene asks to stop, and the guards stop a run that really diverges. Never silent: one
    // line per such step, and the count in summary.json.
    LBMLSM_CHECK(!settings.stop_unconverged(),
                 "implicit coupling did not converge at step "
                     << step << ": the relative residual of the interface forces |F - F~|/|F| = " << residual
                     << " after " << iteration + 1 << " iterations exceeds coupling.implicit.tolerance = "
                     << settings.tolerance() << "; raise coupling.implicit.max_iterations or the tolerance, "
                     << "or use acceleration: IQN_ILS (coupling.implicit.stop_unconverged is set)");
    std::fprintf(stderr,
                 "coupler: warning: implicit coupling: step %lld not converged after %d iterations "
                 "(relative force residual %.3g > tolerance %.3g); continuing with the last iterate\n",
                 static_cast<long long>(step), iteration + 1, residual, settings.tolerance());
  }
  // The accepted iteration's forces start the next step.
  forces_ = std::move(forces_message.arrays[0]);
  if (want_observables)
    record_step_observables(step, state_message.envelope.solid_state(), &forces_message.envelope.fluid_forces());
}

}  // namespace lbmlsm::coupler
