// Closed-form spherical Bessel functions against libstdc++'s std::sph_bessel / std::sph_neumann.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "lbmlsm/analysis/breathing_modes.hpp"
#include "lbmlsm/analysis/root_finding.hpp"
#include "lbmlsm/analysis/spherical_bessel.hpp"
#include "lbmlsm/common/check.hpp"

namespace la = lbmlsm::analysis;

TEST(SphericalBessel, MatchesStandardLibrary) {
  // Agreement to 1e-12 of the envelope of each function (j0 ~ min(1, 1/x), j1 ~ min(x/3, 1/x),
  // y0 ~ 1/x, y1 ~ max(1/x^2, 1/x)) from x = 1e-4 to 200, including the switch to the Taylor
  // series at |x| = 0.25. (Relative to the value itself the comparison is meaningless near the
  // zeros, where std::sph_bessel has absolute, not relative, accuracy. libstdc++ itself is off
  // by 4e-13 of the envelope near x = 180, where our closed form agrees with a long-double
  // evaluation to the last digit.)
  double worst = 0.0;
  for (double x = 1e-4; x < 200.0; x *= 1.013) {
    const double ref[4] = {std::sph_bessel(0, x), std::sph_bessel(1, x), std::sph_neumann(0, x),
                           std::sph_neumann(1, x)};
    const double ours[4] = {la::spherical_j0(x), la::spherical_j1(x), la::spherical_y0(x),
                            la::spherical_y1(x)};
    const double envelope[4] = {std::min(1.0, 1.0 / x), std::min(x / 3.0, 1.0 / x), 1.0 / x,
                                std::max(1.0 / (x * x), 1.0 / x)};
    for (int k = 0; k < 4; ++k) {
      worst = std::max(worst, std::abs(ours[k] - ref[k]) / envelope[k]);
    }
  }
  std::printf("spherical Bessel: worst error / envelope = %.2e\n", worst);
  EXPECT_LT(worst, 1e-12);
  // Our closed forms against the same formulas in long double (x >= 0.25, where no series is
  // used and cancellation is mild): rounding only, below 1e-14 of the envelope (measured 4.8e-15).
  double worst_rounding = 0.0;
  for (double x = 0.25; x < 200.0; x *= 1.013) {
    const long double X = x;
    const long double j1 = (std::sin(X) / X - std::cos(X)) / X;
    const long double y1 = (-std::cos(X) / X - std::sin(X)) / X;
    worst_rounding = std::max(worst_rounding, static_cast<double>(std::abs(la::spherical_j1(x) - j1)) /
                                                  std::min(x / 3.0, 1.0 / x));
    worst_rounding = std::max(worst_rounding, static_cast<double>(std::abs(la::spherical_y1(x) - y1)) /
                                                  std::max(1.0 / (x * x), 1.0 / x));
  }
  std::printf("spherical Bessel: worst rounding error / envelope = %.2e\n", worst_rounding);
  EXPECT_LT(worst_rounding, 1e-14);
  // Continuity across the series switch: the jump equals the derivative times the step.
  const double e = 1e-9;
  EXPECT_NEAR(la::spherical_j1(0.25 + e) - la::spherical_j1(0.25 - e),
              2 * e * la::spherical_j1_derivative(0.25), 1e-16);
  EXPECT_NEAR(la::spherical_j0(0.25 + e) - la::spherical_j0(0.25 - e),
              -2 * e * la::spherical_j1(0.25), 1e-16);
}

TEST(SphericalBessel, DerivativeIdentityOfB20) {
  // f1'(x) = f0(x) - 2 f1(x)/x against central differences (relative 1e-8).
  for (double x : {0.1, 0.3, 1.0, 4.0, 17.0}) {
    const double e = 1e-5 * x;
    const double dj = (la::spherical_j1(x + e) - la::spherical_j1(x - e)) / (2 * e);
    const double dy = (la::spherical_y1(x + e) - la::spherical_y1(x - e)) / (2 * e);
    EXPECT_NEAR(la::spherical_j1_derivative(x), dj, 1e-8 * (std::abs(dj) + 1.0)) << x;
    EXPECT_NEAR(la::spherical_y1_derivative(x), dy, 1e-8 * std::abs(dy)) << x;
  }
}

TEST(RigidCavity, FirstZeroOfJ1) {
  // Eq. (B30): j1(x) = 0, x_1 = 4.493409457909064, x_2 = 7.725251836937707.
  const auto x = la::spherical_j1_zeros(3);
  EXPECT_NEAR(x[0], 4.493409457909064, 1e-14);
  EXPECT_NEAR(x[1], 7.725251836937707, 1e-14);
  EXPECT_NEAR(std::sph_bessel(1, x[2]), 0.0, 1e-15);
  const auto w = la::rigid_cavity_frequencies(45.0, 1.0 / std::sqrt(3.0), 2);
  EXPECT_NEAR(w[0], 4.493409457909064 / (45.0 * std::sqrt(3.0)), 1e-15);
  EXPECT_THROW(la::rigid_cavity_frequencies(-1.0, 1.0, 1), lbmlsm::Error);
}

TEST(RootFinding, BrentAndCloseRootPairs) {
  // Brent to 1e-14 relative on cos x - x (root 0.7390851332151607).
  EXPECT_NEAR(la::brent_root([](double x) { return std::cos(x) - x; }, {0.0, 1.0}),
              0.7390851332151607, 1e-15);
  EXPECT_THROW(la::brent_root([](double x) { return x * x + 1.0; }, {-1.0, 1.0}), lbmlsm::Error);
  // Two roots 1e-6 apart inside one grid cell of width 0.1 (no sign change at the grid points):
  // the local-minimum check must find both.
  const auto f = [](double x) { return (x - 1.0) * (x - 1.000001) + 0.0 * x; };
  la::RootScanOptions options;
  options.start = 0.05;
  options.stop = 10.0;
  const auto roots = la::scan_for_roots(f, 2, [](double) { return 0.1; }, options);
  ASSERT_EQ(roots.size(), 2u);
  EXPECT_NEAR(roots[0], 1.0, 1e-13);
  EXPECT_NEAR(roots[1], 1.000001, 1e-13);
  options.check_close_pairs = false;
  EXPECT_THROW(la::scan_for_roots(f, 1, [](double) { return 0.1; }, options), lbmlsm::Error);
}
