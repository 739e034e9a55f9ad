#pragma once
/// @file relaxation.hpp
/// Relaxation parameters of the Ladd collision operator and their relation to the shear and
/// bulk viscosities (paper Eq. 7, Appendix A).

namespace lbmlsm::fluid {

/// The two hydrodynamic eigenvalues of the linearised collision operator (Eq. A2): λ for the
/// deviatoric (shear) stress, λ_B for the trace (bulk) stress. Both lie in (−2, 0); −1 relaxes
/// the stress to equilibrium in one step. The nine kinetic modes have eigenvalue −1 (App. A).
struct RelaxationParameters {
  double lambda = -1.0;       ///< λ, shear eigenvalue (Eq. 5)
  double lambda_bulk = -1.0;  ///< λ_B, bulk eigenvalue (Eq. 5)
};

/// The dynamic viscosities that a pair of eigenvalues gives at density ρ (Eq. 7).
struct Viscosities {
  double shear_viscosity;  ///< η = −ρ c_f² (1/λ + 1/2)
  double bulk_viscosity;   ///< η_B = −ρ c_f² (2/(3λ_B) + 1/3)
};

/// Inverts Eq. (7): λ = −1/(η/(ρ c_f²) + 1/2), λ_B = −2/(3 η_B/(ρ c_f²) + 1).
/// `density` is the reference fluid density ρ_0 of the scene, `shear_viscosity` η and
/// `bulk_viscosity` η_B are dynamic viscosities in lattice units (η = 1/6 ⇔ λ = −1 and
/// η_B = 1/9 ⇔ λ_B = −1 at ρ_0 = 1).
/// @throws lbmlsm::Error if ρ ≤ 0 or either eigenvalue falls outside (−2, 0); the message gives
///         the values and the allowed viscosity ranges.
RelaxationParameters relaxation_from_viscosities(double density, double shear_viscosity,
                                                 double bulk_viscosity);

/// Eq. (7) forwards: the viscosities of `relaxation` at density ρ.
Viscosities viscosities_from_relaxation(double density, const RelaxationParameters& relaxation);

}  // namespace lbmlsm::fluid
