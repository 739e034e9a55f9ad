#pragma once
/// @file breathing_mode_equations.hpp
/// The characteristic (frequency) functions of Appendix B of Buxton et al., PRE 71, 056707
/// (2005), written without poles so that their roots can be bracketed by sign changes.
/// The breathing frequencies are their positive roots; see breathing_modes.hpp for solvers
/// and for the notation (h^ = h/R, a^ = 1 + h^/2, b^ = 1 - h^/2, s of B21, gamma, f of B28).
#include "lbmlsm/analysis/breathing_modes.hpp"

namespace lbmlsm::analysis {

/// Eq. (B23) multiplied by its denominator and by cos(Omega h^):
///   g(Omega) = [Omega^2 a^b^ + (s Omega^2 a^2 - 1)(s Omega^2 b^2 - 1)] sin(Omega h^)
///              - (1 + s Omega^2 a^b^) Omega h^ cos(Omega h^).
/// Entire in Omega; g ~ Omega^3 at the trivial root Omega = 0.
double vacuo_b23_residual(double Omega, double h_hat, double poisson_ratio);

/// Eq. (B22) cross-multiplied (no poles), with j and y from spherical_bessel.hpp:
///   D22 = [s alpha j0(alpha) - j1(alpha)][s beta y0(beta) - y1(beta)]
///       - [s alpha y0(alpha) - y1(alpha)][s beta j0(beta) - j1(beta)],
/// alpha = Omega a^, beta = Omega b^. Analytically D22 = -g(Omega) / (alpha^2 beta^2).
double vacuo_b22_residual(double Omega, double h_hat, double poisson_ratio);

/// The companion of g that multiplies j0 in Eq. (B27), also multiplied by cos(Omega h^):
///   K(Omega) = (s Omega^2 a^2 - Omega^2 a^b^ - 1) sin(Omega h^)
///              + (Omega h^ + s Omega^3 a^2 b^) cos(Omega h^).
double filled_b27_companion(double Omega, double h_hat, double poisson_ratio);

/// Eq. (B27) multiplied by gamma f cos(Omega h^) j1(gamma Omega b^):
///   F(Omega) = gamma f j1(gamma Omega b^) g(Omega) - s Omega b^ j0(gamma Omega b^) K(Omega).
/// F = -s Omega b^ alpha^2 beta^2 x (the 3x3 boundary-value determinant, in the scaling of
/// the derivation of B27), a nonzero factor on Omega > 0, so every root of F is a genuine
/// mode. (Where j1(gamma Omega b^) = 0, F = -s Omega b^ j0 K with j0 != 0, so a root there
/// needs K = 0 as well, which is a true solution of the boundary-value problem; where
/// cos(Omega h^) = 0 the tan form of B27 reads infinity = infinity but F is regular.)
double filled_b27_residual(double Omega, double h_hat, double poisson_ratio, double gamma,
                           double f);

/// Eq. (B27) as printed: LHS - RHS with tan(Omega h^) and j0/j1 (has poles; for checks only).
double filled_b27_tan_form(double Omega, double h_hat, double poisson_ratio, double gamma,
                           double f);

/// Eq. (B29) multiplied by gamma Omega j1(gamma Omega) Omega_0^2 (pole-free):
///   T(Omega) = (Omega^2 - Omega_0^2) x j1(x) - q Omega^2 j0(x),  x = gamma Omega,
/// with q = rho_f R / (rho_s h) the mass ratio.
double thin_shell_b29_residual(double Omega, double mass_ratio, double gamma,
                               double poisson_ratio);

/// Determinant of the 2x2 boundary-value problem of the shell in vacuo at angular frequency
/// omega: U(r) = A j1(k r) + B y1(k r) (B12, k = omega / c_s) with the traction-free
/// conditions B17 at r = a and r = b, P(a) = P(b) = 0. Each row is divided by (lambda + 2 mu) k.
double vacuo_boundary_determinant(double omega, const ShellParameters& shell);

/// Determinant of the 3x3 boundary-value problem of the filled shell at angular frequency
/// omega, built directly from B12, B13 (D = 0), B17 at r = a with P(a) = 0, B17 at r = b with
/// P(b) = C j0(omega b / c_f), and B19, with the Lame constants of B15 and c_s of B3.
/// Rows 1-2 are divided by (lambda + 2 mu) k_s and the C column multiplied by it (positive
/// factors: the roots and signs are those of the physical determinant).
double filled_boundary_determinant(double omega, const ShellParameters& shell,
                                   double fluid_density, double fluid_sound_speed);

}  // namespace lbmlsm::analysis
