#pragma once
/// @file time_step_stability.hpp
/// Choice and validation of the lattice-spring (velocity Verlet, Eq. (11)) time step.
///
/// Velocity Verlet applied to a normal mode of angular frequency ω is stable iff ω Δt < 2, so
/// the LSM step Δt = Δt_coupling / substeps must satisfy ω_max Δt < 2 for the network's highest
/// mode. For the {100}+{110} network ω_max² ≤ 12k/M = 24E/(5ρ_s); with the paper's E = 67.5 and
/// ρ_s = 11.25 that is ω_max ≈ 5.37, so one LSM step per LBM step (Δt = 1) is unstable.
#include "lbmlsm/solid/spring_network.hpp"

namespace lbmlsm::solid {

/// Outcome of check_stability().
struct StabilityReport {
  /// ω_max used for the decision: √(Lanczos estimate of ω_max²) × 1.02 safety factor, capped by
  /// omega_max_bound.
  double omega_max;
  double omega_max_bound;     ///< √(Gershgorin bound on ω_max²): rigorous upper bound
  double stability_limit_dt;  ///< 2 / omega_max: the largest stable LSM Δt
  int substeps;               ///< LSM steps per coupling step (requested or chosen)
  double lsm_time_step;       ///< coupling_time_step / substeps
  double omega_max_estimate;  ///< √(Lanczos estimate of ω_max²), before the safety factor
};

/// Smallest n ≥ 1 with omega_max · coupling_time_step / n ≤ target_omega_dt. Velocity Verlet is
/// stable for ω Δt < 2; the default 1.5 leaves a 25 % margin. Verlet's frequency error for a mode
/// is 2 arcsin(ωΔt/2)/(ωΔt) − 1: 13 % for the highest mode at ωΔt = 1.5, 4.7 % at 1, and
/// ≈ (ωΔt)²/24 for the slow modes of interest (the R = 50 breathing mode, ωΔt ≈ 0.01: 1e-5).
/// Throws lbmlsm::Error unless omega_max ≥ 0, coupling_time_step > 0, 0 < target < 2.
int choose_substeps(double omega_max, double coupling_time_step, double target_omega_dt = 1.5);

/// Estimates ω_max of network and validates (requested_substeps ≥ 1) or chooses
/// (requested_substeps == 0, via choose_substeps with the default target) the substep count.
/// Throws lbmlsm::Error, naming E, ρ_s, k, M, ω_max, the requested substeps and Δt, the limit
/// 2/ω_max and the smallest stable substep count, if ω_max Δt ≥ 2; also for negative requests.
StabilityReport check_stability(const SpringNetwork& network, int requested_substeps,
                                double coupling_time_step = 1.0);

}  // namespace lbmlsm::solid
