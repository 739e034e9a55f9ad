// Test 8: free breathing of a small shell in vacuo (paper Sec. III A, Eq. (17)).
// Lamb's leading-order frequency ω0 = (1/R)√(2E/(ρ_s(1 − ν))) with ν = 1/4. For R = 12, h = 4,
// E = 67.5, ρ_s = 11.25: ω0 = √16/12 = 1/3, T0 = 6π ≈ 18.85. The h²/R² correction of Eq. (B23)
// (+1.6 % at h/R = 1/2) and the discreteness of a 4-layer shell (paper Fig. 3: ~9 % at h = 2) are
// what the loose 15 % tolerance covers; the precise Eq. (B23) comparison lives elsewhere.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "lbmlsm/solid/lattice_spring_solver.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "lbmlsm/solid/time_step_stability.hpp"
#include "solid_test_support.hpp"

namespace lbmlsm::solid {
namespace {

TEST(SolidBreathing, InVacuoPeriodNearLambAndCentreOfMassFixed) {
  const double R = 12.0, h = 4.0, E = 67.5, rho = 11.25, nu = 0.25;
  const Eigen::Vector3d center(30.5, 40.25, 50.0);
  SpringNetwork net(spherical_shell_sites(R, h), center, E, rho);
  const StabilityReport stability = check_stability(net, 0, 1.0);
  LatticeSpringSolver solver(std::move(net), stability.substeps, 1.0);
  solver.apply_radial_strain(center, 0.01);

  const double omega0 = std::sqrt(2.0 * E / (rho * (1.0 - nu))) / R;
  const double T0 = 2.0 * std::numbers::pi / omega0;
  const Eigen::Vector3d com0 = solver.observables(center).center_of_mass;
  std::vector<double> crossings;
  double previous = solver.observables(center).mean_radial_displacement;
  EXPECT_GT(previous, 0.0);
  double max_com_shift = 0.0;
  const int steps = 80;  // 80 coupling steps × 4 substeps = 320 LSM steps ≈ 4.2 T0
  for (int n = 1; n <= steps; ++n) {
    solver.advance();
    const SolidObservables obs = solver.observables(center);
    max_com_shift = std::max(max_com_shift, (obs.center_of_mass - com0).norm());
    const double now = obs.mean_radial_displacement;
    if ((previous > 0.0) != (now > 0.0)) crossings.push_back(n - now / (now - previous));
    previous = now;
  }
  ASSERT_GE(crossings.size(), 3u);
  const double period = crossings[2] - crossings[0];
  LBMLSM_REPORT(
      "breathing R=12 h=4 (%zu nodes, %d substeps): first period %.4f vs Lamb T0 = %.4f "
      "(omega/omega0 = %.4f); %zu zero crossings; max centre-of-mass shift %.2e",
      solver.network().node_count(), solver.substeps(), period, T0, T0 / period, crossings.size(),
      max_com_shift);
  EXPECT_NEAR(period / T0, 1.0, 0.15);
  EXPECT_LT(max_com_shift, 1e-10);
  EXPECT_LT((com0 - center).norm(), 1e-10);  // symmetric shell: centre of mass = C
}

}  // namespace
}  // namespace lbmlsm::solid
