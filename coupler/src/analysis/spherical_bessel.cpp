/// @file spherical_bessel.cpp
/// Closed-form j0, j1, y0, y1 (Appendix B). See spherical_bessel.hpp.
#include "lbmlsm/analysis/spherical_bessel.hpp"

#include <cmath>

namespace lbmlsm::analysis {

namespace {
// Below this |x| the Taylor series is used for j0 and j1. At |x| = 0.25 the truncated series
// (terms through x^10) has a relative truncation error < 1e-17, while the closed form of j1
// would lose ~eps/x^2 ~ 2e-15 relative; the series is exact to rounding there.
constexpr double kSeriesLimit = 0.25;
}  // namespace

double spherical_j0(double x) {
  if (std::abs(x) < kSeriesLimit) {
    const double x2 = x * x;
    // sin x / x = 1 - x^2/6 + x^4/120 - x^6/5040 + x^8/362880 - x^10/39916800
    return 1.0 + x2 * (-1.0 / 6.0 +
                       x2 * (1.0 / 120.0 +
                             x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362880.0 - x2 / 39916800.0))));
  }
  return std::sin(x) / x;
}

double spherical_j1(double x) {
  if (std::abs(x) < kSeriesLimit) {
    const double x2 = x * x;
    // j1(x) = x/3 - x^3/30 + x^5/840 - x^7/45360 + x^9/3991680 - x^11/518918400
    return x * (1.0 / 3.0 +
                x2 * (-1.0 / 30.0 +
                      x2 * (1.0 / 840.0 +
                            x2 * (-1.0 / 45360.0 +
                                  x2 * (1.0 / 3991680.0 - x2 / 518918400.0)))));
  }
  return (std::sin(x) / x - std::cos(x)) / x;
}

double spherical_y0(double x) { return -std::cos(x) / x; }

double spherical_y1(double x) { return (-std::cos(x) / x - std::sin(x)) / x; }

double spherical_j1_derivative(double x) {
  if (std::abs(x) < kSeriesLimit) {
    const double x2 = x * x;
    // d/dx of the series above.
    return 1.0 / 3.0 +
           x2 * (-3.0 / 30.0 +
                 x2 * (5.0 / 840.0 +
                       x2 * (-7.0 / 45360.0 + x2 * (9.0 / 3991680.0 - 11.0 * x2 / 518918400.0))));
  }
  return spherical_j0(x) - 2.0 * spherical_j1(x) / x;
}

double spherical_y1_derivative(double x) { return spherical_y0(x) - 2.0 * spherical_y1(x) / x; }

}  // namespace lbmlsm::analysis
