#pragma once
/// @file breathing_modes.hpp
/// Analytic breathing-mode (purely radial) frequencies of a spherical elastic shell, in vacuo
/// and filled with an inviscid compressible fluid: Buxton et al., PRE 71, 056707 (2005),
/// Sec. III A (Eq. 17) and Appendix B (Eqs. B1-B30).
///
/// Notation (Appendix B): a = outer radius, b = inner radius, R = (a + b)/2 the middle radius,
/// h = a - b the thickness; hat quantities are divided by R (h^ = h/R, a^ = 1 + h^/2,
/// b^ = 1 - h^/2). c_s is the longitudinal sound speed of the shell (B3), Omega = omega R / c_s
/// the dimensionless frequency (B24), gamma = c_s / c_f and f = rho_s / rho_f (B28).
///
/// All angular frequencies returned here are in the units of the inputs (lattice units in the
/// paper: omega = Omega c_s / R). The characteristic functions themselves are declared in
/// breathing_mode_equations.hpp.
#include <vector>

namespace lbmlsm::analysis {

/// The elastic shell: middle radius R, thickness h (so a = R + h/2, b = R - h/2), Young's
/// modulus E, density rho_s and Poisson ratio nu (the LSM of Sec. II B has nu = 1/4).
struct ShellParameters {
  double middle_radius;
  double thickness;
  double young_modulus;
  double density;
  double poisson_ratio = 0.25;
};

/// How filled_breathing_frequencies() forms the frequency equation.
enum class FilledFormulation {
  /// Eq. (B27) multiplied by cos(Omega h^) j1(gamma Omega b^) (pole-free, see
  /// filled_b27_residual()); the default.
  pole_free_b27,
  /// The determinant of the 3x3 boundary-value problem of Appendix B for (A, B, C): B17 at
  /// r = a and r = b, and B19 (see filled_boundary_determinant()).
  boundary_value_determinant,
};

/// Throws lbmlsm::Error unless R > 0, 0 < h < 2R, E > 0, rho_s > 0 and -1 < nu < 1/2.
void validate(const ShellParameters& shell);

/// Longitudinal (P-wave) sound speed of the shell material, Eq. (B3):
/// c_s = sqrt(E (1 - nu) / (rho_s (1 + nu)(1 - 2 nu))); for nu = 1/4, c_s = sqrt(6 E / 5 rho_s).
double longitudinal_sound_speed(double young_modulus, double density, double poisson_ratio = 0.25);

/// The Young's modulus that gives longitudinal sound speed c_s (the inverse of Eq. B3).
double young_modulus_for_sound_speed(double sound_speed, double density,
                                     double poisson_ratio = 0.25);

/// The constant s = (lambda + 2 mu) / (4 mu) = (1 - nu) / (2 (1 - 2 nu)) of Eq. (B21).
double shell_constant_s(double poisson_ratio);

/// Lamb's dimensionless frequency, Eq. (B25): Omega_0 = sqrt(2 (1 + nu)(1 - 2 nu)) / (1 - nu).
double lamb_dimensionless_frequency(double poisson_ratio);

/// Lamb's breathing-mode angular frequency of an infinitely thin shell in vacuo, Eqs. (17),
/// (B25): omega_0 = Omega_0 c_s / R = (1/R) sqrt(2 E / (rho_s (1 - nu))).
double lamb_frequency(const ShellParameters& shell);

/// The lowest `count` positive roots Omega of Eq. (B23) for thickness h^ = h/R (the trivial
/// root Omega = 0 excluded), in increasing order, to ~1e-14 relative. Branch 1 is Lamb's mode
/// generalised to finite thickness; branch 2 is the thickness mode, Omega ~ pi / h^.
std::vector<double> vacuo_dimensionless_frequencies(double h_hat, double poisson_ratio = 0.25,
                                                    int count = 2);

/// The lowest `count` breathing-mode angular frequencies of the shell in vacuo (Eq. B23),
/// omega = Omega c_s / R, in increasing order.
std::vector<double> vacuo_breathing_frequencies(const ShellParameters& shell, int count = 2);

/// The lowest `count` positive roots Omega of Eq. (B27), given h^ = h/R, nu,
/// gamma = c_s / c_f and f = rho_s / rho_f (pole-free form, see filled_b27_residual()).
std::vector<double> filled_dimensionless_frequencies(double h_hat, double poisson_ratio,
                                                     double gamma, double f, int count = 2);

/// The lowest `count` breathing-mode angular frequencies of the shell filled with an inviscid
/// fluid of density rho_f and sound speed c_f (Eq. B27), in increasing order. Note that the
/// filled spectrum contains the fluid (cavity) modes as well as the shell modes: as
/// rho_f -> 0 it tends to the union of the roots of B23 and of j1(omega b / c_f) = 0.
std::vector<double> filled_breathing_frequencies(
    const ShellParameters& shell, double fluid_density, double fluid_sound_speed, int count = 2,
    FilledFormulation formulation = FilledFormulation::pole_free_b27);

/// The lowest `count` roots of the thin-shell limit Eq. (B29) as angular frequencies
/// omega = Omega c_s / R (mass ratio rho_f R / (rho_s h), fluid radius R).
std::vector<double> thin_shell_filled_frequencies(const ShellParameters& shell,
                                                  double fluid_density, double fluid_sound_speed,
                                                  int count = 1);

/// The lowest root of Eq. (B29): the thin-shell breathing frequency of the filled shell.
double thin_shell_filled_frequency(const ShellParameters& shell, double fluid_density,
                                   double fluid_sound_speed);

/// The lowest `count` positive roots x of j1(x) = 0, i.e. tan x = x (x_1 = 4.493409457909064).
std::vector<double> spherical_j1_zeros(int count);

/// Radial modes of an inviscid fluid in a rigid spherical cavity, Eq. (B30):
/// j1(omega radius / c_f) = 0, i.e. omega_n = x_n c_f / radius. For the filled shell the
/// cavity radius is the inner radius b.
std::vector<double> rigid_cavity_frequencies(double radius, double sound_speed, int count = 2);

}  // namespace lbmlsm::analysis
