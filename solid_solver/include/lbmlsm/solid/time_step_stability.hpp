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

/// Target ω_max Δt of the automatic substep count (shell.substeps = 0): 0.9 × the Verlet
/// limit 2. ω_max is a rigorous upper bound for a large network (12k/M, see
/// SpringNetwork::lattice_max_eigenvalue), so the reference state is provably stable at any
/// target below 2; the 10 % left (23 % in ω²) covers what the linearisation about the reference
/// state leaves out: at finite strain ε and relative bond rotation θ each spring's tangent
/// stiffness differs from k n nᵀ by at most k(ε + θ) in norm, which can raise ω_max² by a
/// fraction ≲ 3(ε + θ) (Gershgorin over the 18 bonds, relative to 12k): stable up to
/// ε + θ ≈ 7 %, against 1 % in the breathing scenes (an instability would show as energy
/// growth, which the solid guards stop, naming the node). The paper's material (ω_max = √(12k/M) = 5.367) then takes 3
/// substeps per LBM step (ω_max Δt = 1.79) instead of the 4 of the former target 1.5.
/// Verlet's frequency error at a given ωΔt is 2 arcsin(ωΔt/2)/(ωΔt) − 1: 24 % for the highest
/// (zone-boundary, lattice-scale) mode at 1.79, ≈ (ωΔt)²/24 for the modes of interest (the R = 50
/// breathing mode, ωΔt ≈ 0.01: 5e-6, against 3e-6 at 4 substeps). Scenes with a wall keep the
/// target 1.5 for the wall-aware choice (LatticeSpringSolver::set_wall), whose U'' is a
/// prediction.
inline constexpr double kAutomaticOmegaDt = 1.8;

/// Outcome of check_stability().
struct StabilityReport {
  /// ω_max used for the decision: the smaller of omega_max_bound (rigorous) and
  /// √(Lanczos estimate of ω_max²) × 1.02 safety factor (decides for small networks, where the
  /// finite-size deficit puts the true value well below the lattice bound).
  double omega_max;
  /// √ of the tighter rigorous upper bound on ω_max²: min(Gershgorin, 12 k_max/M).
  double omega_max_bound;
  double stability_limit_dt;  ///< 2 / omega_max: the largest stable LSM Δt
  int substeps;               ///< LSM steps per coupling step (requested or chosen)
  double lsm_time_step;       ///< coupling_time_step / substeps
  /// √(Lanczos estimate of ω_max²), before the safety factor. Partial when the iteration
  /// stopped early because 1.02 × it reached omega_max_bound (then the bound decides, and more
  /// iterations could only raise the estimate): a lower bound on ω_max either way.
  double omega_max_estimate;
  int lanczos_iterations;  ///< Lanczos steps taken (≤ 300; fewer when the bound decides)
};

/// Smallest n ≥ 1 with omega_max · coupling_time_step / n ≤ target_omega_dt. Velocity Verlet is
/// stable for ω Δt < 2; the default kAutomaticOmegaDt leaves a 10 % margin (see there).
/// Throws lbmlsm::Error unless omega_max ≥ 0, coupling_time_step > 0, 0 < target < 2.
int choose_substeps(double omega_max, double coupling_time_step,
                    double target_omega_dt = kAutomaticOmegaDt);

/// Estimates ω_max of network and validates (requested_substeps ≥ 1) or chooses
/// (requested_substeps == 0, via choose_substeps with the default target) the substep count.
/// Throws lbmlsm::Error, naming E, ρ_s, k, M, ω_max, the requested substeps and Δt, the limit
/// 2/ω_max and the smallest stable substep count, if ω_max Δt ≥ 2; also for negative requests.
StabilityReport check_stability(const SpringNetwork& network, int requested_substeps,
                                double coupling_time_step = 1.0);

}  // namespace lbmlsm::solid
