#include "lbmlsm/solid/time_step_stability.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm::solid {

namespace {

// Safety factor on the Lanczos estimate: the Ritz value approaches ω_max² from below (it
// decides only where it is below the rigorous bound, i.e. for small networks).
constexpr double kEstimateSafety = 1.02;
// Velocity Verlet is stable for ω Δt < 2 (Eq. 11 applied to a harmonic mode).
constexpr double kVerletLimit = 2.0;
// Lanczos steps at most (the estimate's default).
constexpr int kLanczosIterations = 300;

// Smallest n ≥ 1 with x / n ≤ target (strict = false) or x / n < target (strict = true),
// evaluated with the same floating-point division the caller's test uses.
int smallest_substeps(double x, double target, bool strict) {
  const double guess = std::ceil(x / target);
  LBMLSM_CHECK(guess < static_cast<double>(std::numeric_limits<int>::max() / 2),
               "lattice spring time step: omega_max * dt = " << x << " would need more than "
                                                             << std::numeric_limits<int>::max() / 2
                                                             << " substeps");
  int n = std::max(1, static_cast<int>(guess));
  const auto ok = [&](int m) { return strict ? x / m < target : x / m <= target; };
  while (n > 1 && ok(n - 1)) --n;  // guard against rounding in the ceil above
  while (!ok(n)) ++n;
  return n;
}

}  // namespace

int choose_substeps(double omega_max, double coupling_time_step, double target_omega_dt) {
  LBMLSM_CHECK(std::isfinite(omega_max) && omega_max >= 0.0,
               "choose_substeps: omega_max = " << omega_max << " must be finite and >= 0");
  LBMLSM_CHECK(std::isfinite(coupling_time_step) && coupling_time_step > 0.0,
               "choose_substeps: coupling time step = " << coupling_time_step
                                                        << " must be positive and finite");
  LBMLSM_CHECK(
      std::isfinite(target_omega_dt) && target_omega_dt > 0.0 && target_omega_dt < kVerletLimit,
      "choose_substeps: target omega_max*dt = "
          << target_omega_dt << " must lie in (0, 2), the velocity Verlet stability range");
  return smallest_substeps(omega_max * coupling_time_step, target_omega_dt, false);
}

StabilityReport check_stability(const SpringNetwork& network, int requested_substeps,
                                double coupling_time_step) {
  LBMLSM_CHECK(requested_substeps >= 0,
               "lattice spring substeps = " << requested_substeps
                                            << " must be >= 1, or 0 to choose automatically");
  LBMLSM_CHECK(std::isfinite(coupling_time_step) && coupling_time_step > 0.0,
               "lattice spring stability: coupling time step = " << coupling_time_step
                                                                 << " must be positive and finite");
  StabilityReport report{};
  const double bound =
      std::min(network.gershgorin_max_eigenvalue(), network.lattice_max_eigenvalue());
  // The Lanczos estimate decides only while 1.02 × it stays below the bound. It grows with
  // every iteration, so once it reaches bound / 1.02² (a hair above, against rounding) the
  // bound decides whatever the remaining iterations give: stop there. For a large network that
  // is a few tens of iterations instead of 300 (paper scale: 11.6 s of start-up otherwise).
  const double stop_at = bound / (kEstimateSafety * kEstimateSafety) * (1.0 + 1e-12);
  const double estimate =
      network.estimate_max_eigenvalue(kLanczosIterations, stop_at, &report.lanczos_iterations);
  report.omega_max_estimate = std::sqrt(std::max(estimate, 0.0));
  report.omega_max_bound = std::sqrt(std::max(bound, 0.0));
  // The bound is rigorous, so the safety factor never needs to exceed it.
  report.omega_max = std::min(kEstimateSafety * report.omega_max_estimate, report.omega_max_bound);
  report.stability_limit_dt = report.omega_max > 0.0 ? kVerletLimit / report.omega_max
                                                     : std::numeric_limits<double>::infinity();
  const double omega_dt_coupling = report.omega_max * coupling_time_step;
  const int smallest_stable = smallest_substeps(omega_dt_coupling, kVerletLimit, true);
  const int suggested = choose_substeps(report.omega_max, coupling_time_step);

  report.substeps = requested_substeps == 0 ? suggested : requested_substeps;
  report.lsm_time_step = coupling_time_step / report.substeps;
  LBMLSM_CHECK(omega_dt_coupling / report.substeps < kVerletLimit,
               "lattice spring time step unstable: E = "
                   << network.young_modulus() << ", rho_s = " << network.density()
                   << " give k = 2E/5 = " << network.spring_constant()
                   << ", M = " << network.node_mass() << " and omega_max = " << report.omega_max
                   << " (the smaller of " << kEstimateSafety << " x Lanczos estimate "
                   << report.omega_max_estimate << " and the rigorous bound "
                   << report.omega_max_bound << "); requested substeps = "
                   << requested_substeps << " gives LSM dt = " << coupling_time_step << "/"
                   << requested_substeps << " = " << report.lsm_time_step
                   << ", but velocity Verlet needs dt < 2/omega_max = " << report.stability_limit_dt
                   << ". Use substeps >= " << smallest_stable
                   << " (or substeps = 0 to choose automatically: " << suggested
                   << " for omega_max*dt <= " << kAutomaticOmegaDt << ")");
  return report;
}

}  // namespace lbmlsm::solid
