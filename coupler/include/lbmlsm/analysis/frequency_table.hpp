#pragma once
/// @file frequency_table.hpp
/// The analytic curves of Fig. 6 of Buxton et al., PRE 71, 056707 (2005): the dimensionless
/// breathing-mode frequencies omega R / c_f as functions of c_s / c_f, c_f fixed and c_s varied
/// through the Young's modulus (Eq. B3), for the shell in vacuo (B23), the fluid-filled shell
/// (B27), the rigid cavity of radius b (B30), Lamb's thin shell (B25) and the thin filled
/// shell (B29). Used by the breathing_table executable.
#include <iosfwd>
#include <vector>

namespace lbmlsm::analysis {

/// Parameters of the sweep (defaults: the paper's R = 50, h = 10, rho_s = 11.25, rho_f = 1,
/// c_f = 1/sqrt(3), nu = 1/4, c_s/c_f from 0.5 to 3.87).
struct BreathingTableOptions {
  double middle_radius = 50.0;
  double thickness = 10.0;
  double shell_density = 11.25;
  double fluid_density = 1.0;
  double fluid_sound_speed = 0.57735026918962576;  // 1/sqrt(3), the D3Q19 value
  double poisson_ratio = 0.25;
  double ratio_min = 0.5;   ///< first c_s / c_f
  double ratio_max = 3.87;  ///< last c_s / c_f
  int points = 100;         ///< number of c_s / c_f values (uniform, >= 2)
  int branches = 2;         ///< branches per family
};

/// One c_s / c_f value; all frequencies as omega R / c_f.
struct BreathingTableRow {
  double sound_speed_ratio;         ///< gamma = c_s / c_f
  double young_modulus;             ///< E giving c_s at rho_s (Eq. B3 inverted)
  double lamb;                      ///< Omega_0 gamma (Eq. B25)
  std::vector<double> vacuo;        ///< lowest roots of B23
  std::vector<double> filled;       ///< lowest roots of B27
  std::vector<double> rigid_cavity; ///< roots of B30 with radius b: x_n R / b
  double thin_shell_filled;         ///< lowest root of B29
};

/// Computes the table (throws lbmlsm::Error on invalid options).
std::vector<BreathingTableRow> breathing_frequency_table(const BreathingTableOptions& options);

/// Writes the table as CSV with a header line (columns: cs_over_cf, young_modulus, lamb,
/// vacuo_1.., filled_1.., rigid_cavity_1.., thin_shell_filled_1), 12 significant digits.
void write_breathing_table_csv(std::ostream& out, const std::vector<BreathingTableRow>& rows);

}  // namespace lbmlsm::analysis
