#include "lbmlsm/fluid/relaxation.hpp"

#include <cmath>
#include <limits>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/fluid/d3q19.hpp"

namespace lbmlsm::fluid {

namespace {

// Eq. (7), forwards. At the ends of the allowed eigenvalue range (−2, 0) these give the ends of
// the allowed viscosity ranges, which the error messages print.
// (The + 0.0 turns the −0 at λ = −2 into 0 for printing.)
double shear_from_lambda(double density, double lambda) {
  return -density * D3Q19::cs2 * (1.0 / lambda + 0.5) + 0.0;
}
double bulk_from_lambda(double density, double lambda_bulk) {
  return -density * D3Q19::cs2 * (2.0 / (3.0 * lambda_bulk) + 1.0 / 3.0) + 0.0;
}

// η(λ) and η_B(λ_B) grow monotonically on (−2, 0) towards +∞ as λ → 0⁻.
constexpr double kLambdaMin = -2.0;

}  // namespace

RelaxationParameters relaxation_from_viscosities(double density, double shear_viscosity,
                                                 double bulk_viscosity) {
  LBMLSM_CHECK(std::isfinite(density) && density > 0.0,
               "fluid density rho_0 = " << density << " must be positive");
  const double cs2 = D3Q19::cs2;
  RelaxationParameters r;
  // Eq. (7) solved for the eigenvalues.
  r.lambda = -1.0 / (shear_viscosity / (density * cs2) + 0.5);
  r.lambda_bulk = -2.0 / (3.0 * bulk_viscosity / (density * cs2) + 1.0);
  const double inf = std::numeric_limits<double>::infinity();
  LBMLSM_CHECK(
      std::isfinite(shear_viscosity) && r.lambda > kLambdaMin && r.lambda < 0.0,
      "shear viscosity eta = " << shear_viscosity << " at density rho_0 = " << density
                               << " gives the shear eigenvalue lambda = " << r.lambda
                               << " (Eq. 7), outside the stable range (-2, 0); eta must lie in ("
                               << shear_from_lambda(density, kLambdaMin) << ", " << inf << ")");
  LBMLSM_CHECK(
      std::isfinite(bulk_viscosity) && r.lambda_bulk > kLambdaMin && r.lambda_bulk < 0.0,
      "bulk viscosity eta_B = " << bulk_viscosity << " at density rho_0 = " << density
                                << " gives the bulk eigenvalue lambda_B = " << r.lambda_bulk
                                << " (Eq. 7), outside the stable range (-2, 0); eta_B must lie in ("
                                << bulk_from_lambda(density, kLambdaMin) << ", " << inf << ")");
  return r;
}

Viscosities viscosities_from_relaxation(double density, const RelaxationParameters& relaxation) {
  return {shear_from_lambda(density, relaxation.lambda),
          bulk_from_lambda(density, relaxation.lambda_bulk)};
}

}  // namespace lbmlsm::fluid
