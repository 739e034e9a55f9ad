#pragma once
/// @file spherical_bessel.hpp
/// Closed-form spherical Bessel functions of orders 0 and 1 (Appendix B, Eqs. B12, B13).
///
///   j0(x) = sin x / x,            j1(x) = sin x / x^2 - cos x / x,
///   y0(x) = -cos x / x,           y1(x) = -cos x / x^2 - sin x / x.
///
/// j0 and j1 switch to their Taylor series for small |x|, where the closed form of j1 loses
/// digits by cancellation (relative error ~ eps / x^2). y0, y1 are singular at x = 0.

namespace lbmlsm::analysis {

/// Spherical Bessel function of the first kind, order 0: j0(x) = sin x / x (j0(0) = 1).
double spherical_j0(double x);

/// Spherical Bessel function of the first kind, order 1: j1(x) = sin x / x^2 - cos x / x.
double spherical_j1(double x);

/// Spherical Bessel function of the second kind, order 0: y0(x) = -cos x / x (x != 0).
double spherical_y0(double x);

/// Spherical Bessel function of the second kind, order 1: y1(x) = -cos x / x^2 - sin x / x.
double spherical_y1(double x);

/// First-order derivative identity used under Eq. (B20): f1'(x) = f0(x) - 2 f1(x) / x
/// for f = j or y; these return d j1/dx and d y1/dx.
double spherical_j1_derivative(double x);
double spherical_y1_derivative(double x);

}  // namespace lbmlsm::analysis
