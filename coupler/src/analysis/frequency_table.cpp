/// @file frequency_table.cpp
/// The Fig. 6 sweep. See frequency_table.hpp.
#include "lbmlsm/analysis/frequency_table.hpp"

#include <ostream>

#include "lbmlsm/analysis/breathing_modes.hpp"
#include "lbmlsm/common/check.hpp"

namespace lbmlsm::analysis {

std::vector<BreathingTableRow> breathing_frequency_table(const BreathingTableOptions& options) {
  LBMLSM_CHECK(options.points >= 2, "breathing table: points = " << options.points
                                                                 << " must be at least 2");
  LBMLSM_CHECK(options.branches >= 1, "breathing table: branches = " << options.branches
                                                                     << " must be at least 1");
  LBMLSM_CHECK(options.ratio_min > 0.0 && options.ratio_max > options.ratio_min,
               "breathing table: need 0 < c_s/c_f min (" << options.ratio_min << ") < max ("
                                                         << options.ratio_max << ")");
  const double R = options.middle_radius;
  const double cf = options.fluid_sound_speed;
  const double b = R - 0.5 * options.thickness;
  const std::vector<double> cavity = rigid_cavity_frequencies(b, cf, options.branches);
  std::vector<BreathingTableRow> rows;
  rows.reserve(static_cast<std::size_t>(options.points));
  for (int i = 0; i < options.points; ++i) {
    const double gamma = options.ratio_min + (options.ratio_max - options.ratio_min) * i /
                                                 (options.points - 1);
    ShellParameters shell;
    shell.middle_radius = R;
    shell.thickness = options.thickness;
    shell.density = options.shell_density;
    shell.poisson_ratio = options.poisson_ratio;
    shell.young_modulus =
        young_modulus_for_sound_speed(gamma * cf, options.shell_density, options.poisson_ratio);
    BreathingTableRow row;
    row.sound_speed_ratio = gamma;
    row.young_modulus = shell.young_modulus;
    const double to_dimensionless = R / cf;  // omega -> omega R / c_f
    row.lamb = lamb_frequency(shell) * to_dimensionless;
    for (double w : vacuo_breathing_frequencies(shell, options.branches)) {
      row.vacuo.push_back(w * to_dimensionless);
    }
    for (double w : filled_breathing_frequencies(shell, options.fluid_density, cf,
                                                 options.branches)) {
      row.filled.push_back(w * to_dimensionless);
    }
    for (double w : cavity) row.rigid_cavity.push_back(w * to_dimensionless);
    row.thin_shell_filled =
        thin_shell_filled_frequency(shell, options.fluid_density, cf) * to_dimensionless;
    rows.push_back(row);
  }
  return rows;
}

void write_breathing_table_csv(std::ostream& out, const std::vector<BreathingTableRow>& rows) {
  if (rows.empty()) return;
  const std::size_t nv = rows.front().vacuo.size();
  const std::size_t nf = rows.front().filled.size();
  const std::size_t nc = rows.front().rigid_cavity.size();
  out << "cs_over_cf,young_modulus,lamb";
  for (std::size_t k = 1; k <= nv; ++k) out << ",vacuo_" << k;
  for (std::size_t k = 1; k <= nf; ++k) out << ",filled_" << k;
  for (std::size_t k = 1; k <= nc; ++k) out << ",rigid_cavity_" << k;
  out << ",thin_shell_filled_1\n";
  const auto old_precision = out.precision(12);
  for (const BreathingTableRow& row : rows) {
    out << row.sound_speed_ratio << ',' << row.young_modulus << ',' << row.lamb;
    for (double v : row.vacuo) out << ',' << v;
    for (double v : row.filled) out << ',' << v;
    for (double v : row.rigid_cavity) out << ',' << v;
    out << ',' << row.thin_shell_filled << '\n';
  }
  out.precision(old_precision);
}

}  // namespace lbmlsm::analysis
