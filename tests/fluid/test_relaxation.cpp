// Eq. (7): relaxation eigenvalues from the shear and bulk viscosities, and refusal of unstable
// input.
#include <gtest/gtest.h>

#include <string>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/fluid/relaxation.hpp"

namespace lbmlsm::fluid {
namespace {

TEST(Relaxation, PaperDefaultsGiveMinusOne) {
  // η = 1/6 and η_B = 1/9 at ρ = 1 relax the stress in one step (λ = λ_B = −1, Sec. II C).
  const RelaxationParameters r = relaxation_from_viscosities(1.0, 1.0 / 6.0, 1.0 / 9.0);
  EXPECT_NEAR(r.lambda, -1.0, 1e-15);
  EXPECT_NEAR(r.lambda_bulk, -1.0, 1e-15);
}

TEST(Relaxation, DynamicViscosityScalesWithDensity) {
  // Eq. (7) fixes η/ρ: doubling ρ_0 at fixed η halves the kinematic viscosity.
  const RelaxationParameters r = relaxation_from_viscosities(2.0, 1.0 / 3.0, 2.0 / 9.0);
  EXPECT_NEAR(r.lambda, -1.0, 1e-15);
  EXPECT_NEAR(r.lambda_bulk, -1.0, 1e-15);
}

TEST(Relaxation, RoundTripThroughEquationSeven) {
  for (double eta : {0.01, 0.1, 7.0 / 6.0, 5.0}) {
    for (double eta_b : {0.001, 1.0 / 9.0, 40.0 / 6.0}) {
      const double rho = 1.3;
      const RelaxationParameters r = relaxation_from_viscosities(rho, eta, eta_b);
      EXPECT_GT(r.lambda, -2.0);
      EXPECT_LT(r.lambda, 0.0);
      EXPECT_GT(r.lambda_bulk, -2.0);
      EXPECT_LT(r.lambda_bulk, 0.0);
      const Viscosities v = viscosities_from_relaxation(rho, r);
      EXPECT_NEAR(v.shear_viscosity, eta, 1e-13 * eta);
      EXPECT_NEAR(v.bulk_viscosity, eta_b, 1e-13 * eta_b);
    }
  }
  // The two cases of the shear-wave test: η = 7/6 ⇔ λ = −1/4; η_B = 40/6 ⇔ λ_B = −2/61.
  EXPECT_NEAR(relaxation_from_viscosities(1.0, 7.0 / 6.0, 1.0 / 9.0).lambda, -0.25, 1e-15);
  EXPECT_NEAR(relaxation_from_viscosities(1.0, 1.0 / 6.0, 40.0 / 6.0).lambda_bulk, -2.0 / 61.0,
              1e-15);
}

std::string message_of(double rho, double eta, double eta_b) {
  try {
    relaxation_from_viscosities(rho, eta, eta_b);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Relaxation, RefusesNonPositiveViscositiesWithRanges) {
  const std::string shear = message_of(1.0, -0.05, 1.0 / 9.0);
  ASSERT_FALSE(shear.empty());
  EXPECT_NE(shear.find("eta = -0.05"), std::string::npos) << shear;
  EXPECT_NE(shear.find("(0, inf)"), std::string::npos) << shear;
  const std::string bulk = message_of(1.0, 1.0 / 6.0, 0.0);
  ASSERT_FALSE(bulk.empty());
  EXPECT_NE(bulk.find("eta_B = 0"), std::string::npos) << bulk;
  EXPECT_NE(bulk.find("lambda_B = -2"), std::string::npos) << bulk;
  EXPECT_NE(bulk.find("(0, inf)"), std::string::npos) << bulk;
  EXPECT_FALSE(message_of(0.0, 0.1, 0.1).empty());
  EXPECT_FALSE(message_of(1.0, -1.0 / 6.0, 0.1).empty());  // λ = −∞
  EXPECT_FALSE(message_of(1.0, -1.0, 0.1).empty());        // λ > 0
  EXPECT_FALSE(message_of(1.0, 0.1, -1.0).empty());        // λ_B > 0
  EXPECT_TRUE(message_of(1.0, 1e-6, 1e-6).empty());
}

}  // namespace
}  // namespace lbmlsm::fluid
