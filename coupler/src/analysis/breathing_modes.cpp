/// @file breathing_modes.cpp
/// Breathing-mode frequencies of Appendix B. See breathing_modes.hpp.
#include "lbmlsm/analysis/breathing_modes.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "lbmlsm/analysis/breathing_mode_equations.hpp"
#include "lbmlsm/analysis/root_finding.hpp"
#include "lbmlsm/common/check.hpp"

namespace lbmlsm::analysis {

namespace {
constexpr double kPi = std::numbers::pi;

// Grid for the sign-change scan. The characteristic functions are polynomials in Omega times
// sin/cos(Omega h^) (B23) and, when filled, times j0/j1(gamma Omega b^) (B27). Far from the
// origin their roots are spaced by about pi/h^ (thickness family) and pi/(gamma b^) (cavity
// family), so 64 samples per such half-period leave every root in its own cell except at near-
// degeneracies of the two families (avoided crossings, splitting ~ (rho_f/rho_s)^(1/2)), which
// the golden-section check of scan_for_roots() resolves. Close to the origin the relevant scale
// is Lamb's Omega_0 (and the first cavity root); there the step is 2 % of Omega, which puts
// ~50 points between Omega_0/e and Omega_0.
constexpr double kSamplesPerHalfPeriod = 64.0;
constexpr double kRelativeStep = 0.02;
constexpr double kStartFraction = 1e-3;  // first sample at 1e-3 of the smallest scale

struct ScanGrid {
  double start;
  double stop;
  double max_step;
  double scale;
  double step(double Omega) const {
    return std::min(kRelativeStep * std::max(Omega, 0.05 * scale), max_step);
  }
};

ScanGrid vacuo_grid(double h_hat, double poisson_ratio, int count) {
  const double W0 = lamb_dimensionless_frequency(poisson_ratio);
  const double thickness_half_period = kPi / h_hat;
  ScanGrid grid{};
  grid.scale = std::min(W0, thickness_half_period);
  grid.start = kStartFraction * grid.scale;
  grid.max_step = thickness_half_period / kSamplesPerHalfPeriod;
  grid.stop = 100.0 * (count + 2) * std::max(W0, thickness_half_period);
  return grid;
}

ScanGrid filled_grid(double h_hat, double poisson_ratio, double gamma, int count) {
  const double W0 = lamb_dimensionless_frequency(poisson_ratio);
  const double b_hat = 1.0 - 0.5 * h_hat;
  const double thickness_half_period = kPi / h_hat;
  const double cavity_half_period = kPi / (gamma * b_hat);
  ScanGrid grid{};
  grid.scale = std::min({W0, thickness_half_period, cavity_half_period});
  grid.start = kStartFraction * grid.scale;
  grid.max_step = std::min(thickness_half_period, cavity_half_period) / kSamplesPerHalfPeriod;
  grid.stop = 100.0 * (count + 2) * std::max({W0, thickness_half_period, cavity_half_period});
  return grid;
}

std::vector<double> scan(const std::function<double(double)>& f, const ScanGrid& grid,
                         int count) {
  RootScanOptions options;
  options.start = grid.start;
  options.stop = grid.stop;
  return scan_for_roots(f, count, [&grid](double x) { return grid.step(x); }, options);
}

void validate_fluid(double fluid_density, double fluid_sound_speed) {
  LBMLSM_CHECK(fluid_density > 0.0 && std::isfinite(fluid_density),
               "fluid density rho_f = " << fluid_density << " must be positive");
  LBMLSM_CHECK(fluid_sound_speed > 0.0 && std::isfinite(fluid_sound_speed),
               "fluid sound speed c_f = " << fluid_sound_speed << " must be positive");
}

void validate_count(int count) {
  LBMLSM_CHECK(count >= 1, "the number of requested frequencies (" << count
                                                                   << ") must be at least 1");
}

void validate_dimensionless(double h_hat, double poisson_ratio) {
  LBMLSM_CHECK(h_hat > 0.0 && h_hat < 2.0,
               "relative thickness h/R = " << h_hat << " must lie in (0, 2)");
  LBMLSM_CHECK(poisson_ratio > -1.0 && poisson_ratio < 0.5,
               "Poisson ratio nu = " << poisson_ratio << " must lie in (-1, 1/2)");
}

std::vector<double> to_angular(std::vector<double> Omegas, double sound_speed, double radius) {
  for (double& W : Omegas) W *= sound_speed / radius;  // Eq. (B24)
  return Omegas;
}
}  // namespace

void validate(const ShellParameters& shell) {
  LBMLSM_CHECK(shell.middle_radius > 0.0 && std::isfinite(shell.middle_radius),
               "shell middle radius R = " << shell.middle_radius << " must be positive");
  LBMLSM_CHECK(shell.thickness > 0.0 && shell.thickness < 2.0 * shell.middle_radius,
               "shell thickness h = " << shell.thickness << " must lie in (0, 2R) = (0, "
                                      << 2.0 * shell.middle_radius << ")");
  LBMLSM_CHECK(shell.young_modulus > 0.0 && std::isfinite(shell.young_modulus),
               "shell Young's modulus E = " << shell.young_modulus << " must be positive");
  LBMLSM_CHECK(shell.density > 0.0 && std::isfinite(shell.density),
               "shell density rho_s = " << shell.density << " must be positive");
  LBMLSM_CHECK(shell.poisson_ratio > -1.0 && shell.poisson_ratio < 0.5,
               "Poisson ratio nu = " << shell.poisson_ratio << " must lie in (-1, 1/2)");
}

double longitudinal_sound_speed(double young_modulus, double density, double poisson_ratio) {
  LBMLSM_CHECK(young_modulus > 0.0 && density > 0.0,
               "longitudinal_sound_speed: E = " << young_modulus << " and rho_s = " << density
                                                << " must be positive");
  LBMLSM_CHECK(poisson_ratio > -1.0 && poisson_ratio < 0.5,
               "Poisson ratio nu = " << poisson_ratio << " must lie in (-1, 1/2)");
  const double nu = poisson_ratio;
  // Eq. (B3).
  return std::sqrt(young_modulus * (1.0 - nu) / (density * (1.0 + nu) * (1.0 - 2.0 * nu)));
}

double young_modulus_for_sound_speed(double sound_speed, double density, double poisson_ratio) {
  LBMLSM_CHECK(sound_speed > 0.0 && density > 0.0,
               "young_modulus_for_sound_speed: c_s = " << sound_speed << " and rho_s = "
                                                       << density << " must be positive");
  const double nu = poisson_ratio;
  return density * sound_speed * sound_speed * (1.0 + nu) * (1.0 - 2.0 * nu) / (1.0 - nu);
}

double shell_constant_s(double poisson_ratio) {
  // Eq. (B21).
  return (1.0 - poisson_ratio) / (2.0 * (1.0 - 2.0 * poisson_ratio));
}

double lamb_dimensionless_frequency(double poisson_ratio) {
  const double nu = poisson_ratio;
  // Eq. (B25).
  return std::sqrt(2.0 * (1.0 + nu) * (1.0 - 2.0 * nu)) / (1.0 - nu);
}

double lamb_frequency(const ShellParameters& shell) {
  validate(shell);
  const double cs =
      longitudinal_sound_speed(shell.young_modulus, shell.density, shell.poisson_ratio);
  // Eqs. (B24), (B25); equal to Eq. (17) (1/R) sqrt(2E / (rho_s (1 - nu))).
  return lamb_dimensionless_frequency(shell.poisson_ratio) * cs / shell.middle_radius;
}

std::vector<double> vacuo_dimensionless_frequencies(double h_hat, double poisson_ratio,
                                                    int count) {
  validate_dimensionless(h_hat, poisson_ratio);
  validate_count(count);
  // Roots of Eq. (B23) in the pole-free form g(Omega) (trivial root Omega = 0 excluded: the
  // scan starts at 1e-3 of the smallest scale, where g ~ Omega^3 has a definite sign).
  return scan([=](double W) { return vacuo_b23_residual(W, h_hat, poisson_ratio); },
              vacuo_grid(h_hat, poisson_ratio, count), count);
}

std::vector<double> vacuo_breathing_frequencies(const ShellParameters& shell, int count) {
  validate(shell);
  const double cs =
      longitudinal_sound_speed(shell.young_modulus, shell.density, shell.poisson_ratio);
  return to_angular(vacuo_dimensionless_frequencies(shell.thickness / shell.middle_radius,
                                                    shell.poisson_ratio, count),
                    cs, shell.middle_radius);
}

std::vector<double> filled_dimensionless_frequencies(double h_hat, double poisson_ratio,
                                                     double gamma, double f, int count) {
  validate_dimensionless(h_hat, poisson_ratio);
  validate_count(count);
  LBMLSM_CHECK(gamma > 0.0 && std::isfinite(gamma),
               "sound-speed ratio gamma = c_s/c_f = " << gamma << " must be positive");
  LBMLSM_CHECK(f > 0.0 && std::isfinite(f),
               "density ratio f = rho_s/rho_f = " << f << " must be positive");
  return scan([=](double W) { return filled_b27_residual(W, h_hat, poisson_ratio, gamma, f); },
              filled_grid(h_hat, poisson_ratio, gamma, count), count);
}

std::vector<double> filled_breathing_frequencies(const ShellParameters& shell,
                                                 double fluid_density, double fluid_sound_speed,
                                                 int count, FilledFormulation formulation) {
  validate(shell);
  validate_fluid(fluid_density, fluid_sound_speed);
  validate_count(count);
  const double cs =
      longitudinal_sound_speed(shell.young_modulus, shell.density, shell.poisson_ratio);
  const double R = shell.middle_radius;
  const double h_hat = shell.thickness / R;
  const double gamma = cs / fluid_sound_speed;  // Eq. (B28)
  const double f = shell.density / fluid_density;
  if (formulation == FilledFormulation::pole_free_b27) {
    return to_angular(
        filled_dimensionless_frequencies(h_hat, shell.poisson_ratio, gamma, f, count), cs, R);
  }
  // The 3x3 determinant, scanned directly in omega on the same grid (mapped by B24).
  const ScanGrid g = filled_grid(h_hat, shell.poisson_ratio, gamma, count);
  const double to_omega = cs / R;
  RootScanOptions options;
  options.start = g.start * to_omega;
  options.stop = g.stop * to_omega;
  return scan_for_roots(
      [&](double omega) {
        return filled_boundary_determinant(omega, shell, fluid_density, fluid_sound_speed);
      },
      count, [&](double omega) { return to_omega * g.step(omega / to_omega); }, options);
}

std::vector<double> thin_shell_filled_frequencies(const ShellParameters& shell,
                                                  double fluid_density, double fluid_sound_speed,
                                                  int count) {
  validate(shell);
  validate_fluid(fluid_density, fluid_sound_speed);
  validate_count(count);
  const double cs =
      longitudinal_sound_speed(shell.young_modulus, shell.density, shell.poisson_ratio);
  const double R = shell.middle_radius;
  const double gamma = cs / fluid_sound_speed;
  const double q = fluid_density * R / (shell.density * shell.thickness);  // mass ratio in B29
  const double W0 = lamb_dimensionless_frequency(shell.poisson_ratio);
  const double cavity_half_period = kPi / gamma;
  ScanGrid grid{};
  grid.scale = std::min(W0, cavity_half_period);
  grid.start = kStartFraction * grid.scale;
  grid.max_step = cavity_half_period / kSamplesPerHalfPeriod;
  grid.stop = 100.0 * (count + 2) * std::max(W0, cavity_half_period);
  const double nu = shell.poisson_ratio;
  return to_angular(
      scan([=](double W) { return thin_shell_b29_residual(W, q, gamma, nu); }, grid, count), cs,
      R);
}

double thin_shell_filled_frequency(const ShellParameters& shell, double fluid_density,
                                   double fluid_sound_speed) {
  return thin_shell_filled_frequencies(shell, fluid_density, fluid_sound_speed, 1).front();
}

std::vector<double> spherical_j1_zeros(int count) {
  validate_count(count);
  // x^2 j1(x) = sin x - x cos x has exactly one root in each (n pi, (n + 1/2) pi), n >= 1,
  // where it changes sign from -n pi cos(n pi) to sin((n + 1/2) pi).
  std::vector<double> zeros;
  zeros.reserve(static_cast<std::size_t>(count));
  const auto h = [](double x) { return std::sin(x) - x * std::cos(x); };
  for (int n = 1; n <= count; ++n) {
    zeros.push_back(brent_root(h, {n * kPi, (n + 0.5) * kPi}, 1e-15));
  }
  return zeros;
}

std::vector<double> rigid_cavity_frequencies(double radius, double sound_speed, int count) {
  LBMLSM_CHECK(radius > 0.0 && sound_speed > 0.0,
               "rigid_cavity_frequencies: radius = " << radius << " and sound speed = "
                                                     << sound_speed << " must be positive");
  // Eq. (B30): j1(omega radius / c_f) = 0.
  return to_angular(spherical_j1_zeros(count), sound_speed, radius);
}

}  // namespace lbmlsm::analysis
