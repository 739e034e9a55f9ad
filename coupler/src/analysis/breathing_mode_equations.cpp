/// @file breathing_mode_equations.cpp
/// Pole-free characteristic functions of Appendix B. See breathing_mode_equations.hpp.
#include "lbmlsm/analysis/breathing_mode_equations.hpp"

#include <Eigen/Dense>
#include <cmath>

#include "lbmlsm/analysis/spherical_bessel.hpp"

namespace lbmlsm::analysis {

namespace {
struct Hats {
  double h;  // h^ = h/R
  double a;  // a^ = a/R = 1 + h^/2 (outer surface)
  double b;  // b^ = b/R = 1 - h^/2 (inner surface)
};
Hats hats(double h_hat) { return {h_hat, 1.0 + 0.5 * h_hat, 1.0 - 0.5 * h_hat}; }
}  // namespace

double vacuo_b23_residual(double Omega, double h_hat, double poisson_ratio) {
  const Hats g = hats(h_hat);
  const double s = shell_constant_s(poisson_ratio);
  const double W2 = Omega * Omega;
  // Eq. (B23): tan(W h)/(W h) = (1 + s W^2 a b) / (W^2 a b + (s W^2 a^2 - 1)(s W^2 b^2 - 1)),
  // multiplied by the right-hand denominator and by W h cos(W h).
  const double denominator = W2 * g.a * g.b + (s * W2 * g.a * g.a - 1.0) * (s * W2 * g.b * g.b - 1.0);
  const double numerator = 1.0 + s * W2 * g.a * g.b;
  const double phase = Omega * g.h;
  return denominator * std::sin(phase) - numerator * phase * std::cos(phase);
}

double vacuo_b22_residual(double Omega, double h_hat, double poisson_ratio) {
  const Hats g = hats(h_hat);
  const double s = shell_constant_s(poisson_ratio);
  const double alpha = Omega * g.a;  // omega a / c_s
  const double beta = Omega * g.b;   // omega b / c_s
  // The bracketed combinations of Eq. (B20) at r = a and r = b.
  const double ja = s * alpha * spherical_j0(alpha) - spherical_j1(alpha);
  const double ya = s * alpha * spherical_y0(alpha) - spherical_y1(alpha);
  const double jb = s * beta * spherical_j0(beta) - spherical_j1(beta);
  const double yb = s * beta * spherical_y0(beta) - spherical_y1(beta);
  // Eq. (B22) ya/ja = yb/jb, cross-multiplied.
  return ja * yb - ya * jb;
}

double filled_b27_companion(double Omega, double h_hat, double poisson_ratio) {
  const Hats g = hats(h_hat);
  const double s = shell_constant_s(poisson_ratio);
  const double W2 = Omega * Omega;
  const double phase = Omega * g.h;
  // The bracket on the right-hand side of Eq. (B27), multiplied by cos(W h).
  return (s * W2 * g.a * g.a - W2 * g.a * g.b - 1.0) * std::sin(phase) +
         (phase + s * W2 * Omega * g.a * g.a * g.b) * std::cos(phase);
}

double filled_b27_residual(double Omega, double h_hat, double poisson_ratio, double gamma,
                           double f) {
  const Hats g = hats(h_hat);
  const double s = shell_constant_s(poisson_ratio);
  const double x = gamma * Omega * g.b;  // omega b / c_f
  return gamma * f * spherical_j1(x) * vacuo_b23_residual(Omega, h_hat, poisson_ratio) -
         s * Omega * g.b * spherical_j0(x) * filled_b27_companion(Omega, h_hat, poisson_ratio);
}

double filled_b27_tan_form(double Omega, double h_hat, double poisson_ratio, double gamma,
                           double f) {
  const Hats g = hats(h_hat);
  const double s = shell_constant_s(poisson_ratio);
  const double W2 = Omega * Omega;
  const double phase = Omega * g.h;
  const double t = std::tan(phase);
  const double x = gamma * Omega * g.b;
  const double lhs =
      (W2 * g.a * g.b + (s * W2 * g.a * g.a - 1.0) * (s * W2 * g.b * g.b - 1.0)) * t -
      (1.0 + s * W2 * g.a * g.b) * phase;
  const double rhs = s * Omega * g.b / (gamma * f) * spherical_j0(x) / spherical_j1(x) *
                     ((s * W2 * g.a * g.a - W2 * g.a * g.b - 1.0) * t + phase +
                      s * W2 * Omega * g.a * g.a * g.b);
  return lhs - rhs;
}

double thin_shell_b29_residual(double Omega, double mass_ratio, double gamma,
                               double poisson_ratio) {
  const double W0 = lamb_dimensionless_frequency(poisson_ratio);
  const double x = gamma * Omega;  // omega R / c_f
  // Eq. (B29) [1 - q j0(x)/(x j1(x))] (W/W0)^2 = 1, times x j1(x) W0^2.
  return (Omega * Omega - W0 * W0) * x * spherical_j1(x) -
         mass_ratio * Omega * Omega * spherical_j0(x);
}

namespace {
/// Row of B17 at radius r for U = A j1(k r) + B y1(k r), divided by (lambda + 2 mu) k:
/// [(lambda + 2 mu) U'(r) + 2 lambda U(r) / r] / ((lambda + 2 mu) k) per unit A and B.
Eigen::Vector2d traction_row(double k, double r, double lambda, double mu) {
  const double m = lambda + 2.0 * mu;
  const double x = k * r;
  const double c = 2.0 * lambda / (m * x);
  return {spherical_j1_derivative(x) + c * spherical_j1(x),
          spherical_y1_derivative(x) + c * spherical_y1(x)};
}

struct Lame {
  double lambda;
  double mu;
};
Lame lame_constants(const ShellParameters& shell) {
  // Eq. (B15).
  const double E = shell.young_modulus;
  const double nu = shell.poisson_ratio;
  return {E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), E / (2.0 * (1.0 + nu))};
}
}  // namespace

double vacuo_boundary_determinant(double omega, const ShellParameters& shell) {
  const Lame lm = lame_constants(shell);
  const double cs = longitudinal_sound_speed(shell.young_modulus, shell.density,
                                             shell.poisson_ratio);
  const double k = omega / cs;
  const double a = shell.middle_radius + 0.5 * shell.thickness;
  const double b = shell.middle_radius - 0.5 * shell.thickness;
  Eigen::Matrix2d m;
  m.row(0) = traction_row(k, a, lm.lambda, lm.mu).transpose();
  m.row(1) = traction_row(k, b, lm.lambda, lm.mu).transpose();
  return m.determinant();
}

double filled_boundary_determinant(double omega, const ShellParameters& shell,
                                   double fluid_density, double fluid_sound_speed) {
  const Lame lm = lame_constants(shell);
  const double m_modulus = lm.lambda + 2.0 * lm.mu;
  const double cs = longitudinal_sound_speed(shell.young_modulus, shell.density,
                                             shell.poisson_ratio);
  const double ks = omega / cs;                 // shell wave number (B12)
  const double kf = omega / fluid_sound_speed;  // fluid wave number (B13)
  const double a = shell.middle_radius + 0.5 * shell.thickness;
  const double b = shell.middle_radius - 0.5 * shell.thickness;
  // Unknowns (A, B, C~) with C = (lambda + 2 mu) k_s C~.
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  // B17 at r = a with P(a) = 0.
  m.block<1, 2>(0, 0) = traction_row(ks, a, lm.lambda, lm.mu).transpose();
  // B17 at r = b: sigma_rr(b) = -P(b), P(b) = C j0(k_f b).
  m.block<1, 2>(1, 0) = traction_row(ks, b, lm.lambda, lm.mu).transpose();
  m(1, 2) = spherical_j0(kf * b);
  // B19: U(b) = P'(b) / (rho_f omega^2), P'(b) = -C k_f j1(k_f b).
  m(2, 0) = spherical_j1(ks * b);
  m(2, 1) = spherical_y1(ks * b);
  m(2, 2) = m_modulus * ks * kf * spherical_j1(kf * b) / (fluid_density * omega * omega);
  return m.determinant();
}

}  // namespace lbmlsm::analysis
