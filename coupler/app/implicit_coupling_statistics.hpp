#pragma once
/// @file implicit_coupling_statistics.hpp
/// What the sub-iterations of implicit coupling did over a run (summary.json's
/// "implicit_coupling", docs/output.md): iterations per step, the steps that ended at
/// max_iterations unconverged and their residuals. Non-convergence is never silent: each such
/// step is also warned about on stderr as it happens (co_simulation_implicit.cpp).
#include <cstdint>
#include <map>

#include "lbmlsm/common/json_object.hpp"
#include "lbmlsm/proto/scenario.pb.h"

namespace lbmlsm::coupler {

class ImplicitCouplingStatistics {
 public:
  /// One step's end: `iterations` (≥ 1) taken, the relative residual of the last one,
  /// `converged` whether it met the tolerance.
  void add_step(std::int64_t step, int iterations, double residual, bool converged);
  /// The block for summary.json, with the scene's settings.
  JsonObject to_json(const proto::ImplicitCoupling& settings) const;
  std::int64_t steps() const { return steps_; }
  std::int64_t iterations() const { return iterations_; }
  std::int64_t unconverged_steps() const { return unconverged_steps_; }

 private:
  std::int64_t steps_ = 0, iterations_ = 0, unconverged_steps_ = 0;
  std::int64_t first_unconverged_step_ = 0;
  int max_iterations_seen_ = 0;
  double max_unconverged_residual_ = 0, max_converged_residual_ = 0;
  std::map<int, std::int64_t> histogram_;  // iterations -> steps
};

}  // namespace lbmlsm::coupler
