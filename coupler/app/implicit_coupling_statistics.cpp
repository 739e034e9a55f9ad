#include "implicit_coupling_statistics.hpp"

#include <algorithm>
#include <string>

namespace lbmlsm::coupler {

void ImplicitCouplingStatistics::add_step(std::int64_t step, int iterations, double residual, bool converged) {
  ++steps_;
  iterations_ += iterations;
  max_iterations_seen_ = std::max(max_iterations_seen_, iterations);
  ++histogram_[iterations];
  if (converged) {
    max_converged_residual_ = std::max(max_converged_residual_, residual);
  } else {
    if (unconverged_steps_ == 0) first_unconverged_step_ = step;
    ++unconverged_steps_;
    max_unconverged_residual_ = std::max(max_unconverged_residual_, residual);
  }
}

JsonObject ImplicitCouplingStatistics::to_json(const proto::ImplicitCoupling& settings) const {
  JsonObject o;
  o.set("acceleration", proto::ImplicitCoupling::Acceleration_Name(settings.acceleration()))
      .set("tolerance", settings.tolerance())
      .set("max_iterations", settings.max_iterations())
      .set("initial_relaxation", settings.initial_relaxation())
      .set("reuse", settings.reuse())
      .set("steps", static_cast<long long>(steps_))
      .set("iterations", static_cast<long long>(iterations_))
      .set("mean_iterations", steps_ > 0 ? static_cast<double>(iterations_) / static_cast<double>(steps_) : 0.0)
      .set("max_iterations_taken", max_iterations_seen_)
      .set("max_converged_residual", max_converged_residual_)
      .set("unconverged_steps", static_cast<long long>(unconverged_steps_));
  if (unconverged_steps_ > 0)
    o.set("first_unconverged_step", static_cast<long long>(first_unconverged_step_))
        .set("max_unconverged_residual", max_unconverged_residual_);
  JsonObject histogram;  // "iterations": steps, in increasing order
  for (const auto& [iterations, count] : histogram_)
    histogram.set(std::to_string(iterations), static_cast<long long>(count));
  o.set("steps_by_iterations", histogram);
  return o;
}

}  // namespace lbmlsm::coupler
