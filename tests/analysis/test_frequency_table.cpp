// The analytic curves of Fig. 6: omega R / c_f against c_s / c_f (B23, B27, B30).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "lbmlsm/analysis/breathing_mode_equations.hpp"
#include "lbmlsm/analysis/breathing_modes.hpp"
#include "lbmlsm/analysis/frequency_table.hpp"
#include "independent_appendix_b.hpp"

namespace la = lbmlsm::analysis;
namespace oracle = lbmlsm::analysis::oracle;

TEST(FrequencyTable, Fig6BranchesAreMonotoneAndComplete) {
  la::BreathingTableOptions options;  // R = 50, h = 10, rho_s = 11.25, rho_f = 1, c_f = 1/sqrt 3
  options.points = 675;               // c_s/c_f step 0.005
  const auto rows = la::breathing_frequency_table(options);
  ASSERT_EQ(rows.size(), 675u);
  // Omega_k = omega R / c_s of the free shell at h/R = 0.2 from the independent oracle (2x2
  // boundary-value determinant with std::sph_bessel, bisection; independent_appendix_b.hpp).
  const oracle::Shell unit{1.0, 0.2, 2.5, 1.0};
  const double cs = oracle::elastic(unit).cs;
  const std::vector<double> W = oracle::roots(
      [&](double w) { return oracle::vacuo_determinant(w, unit); }, 0.01 * cs, 2e-3 * cs, 2);
  ASSERT_EQ(W.size(), 2u);
  const double W1 = W[0] / cs, W2 = W[1] / cs;
  double max_slope[2] = {0.0, 0.0};
  double worst_vacuo = 0.0;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const auto& r = rows[i];
    // In vacuo the curves are the straight lines Omega_k c_s/c_f. Tolerance 1e-14: both roots
    // are bracketed to machine precision (measured worst below).
    EXPECT_NEAR(r.vacuo[0], W1 * r.sound_speed_ratio, 1e-14 * r.vacuo[0]);
    EXPECT_NEAR(r.vacuo[1], W2 * r.sound_speed_ratio, 1e-14 * r.vacuo[1]);
    worst_vacuo = std::max({worst_vacuo, std::abs(r.vacuo[0] / (W1 * r.sound_speed_ratio) - 1.0),
                            std::abs(r.vacuo[1] / (W2 * r.sound_speed_ratio) - 1.0)});
    // The filled branches lie below the rigid-cavity roots x_k R/b (approached from below as
    // the shell stiffens).
    EXPECT_LT(r.filled[0], r.rigid_cavity[0]);
    EXPECT_LT(r.filled[1], r.rigid_cavity[1]);
    EXPECT_LT(r.filled[0], r.filled[1]);
    if (i > 0) {
      const auto& p = rows[i - 1];
      const double dg = r.sound_speed_ratio - p.sound_speed_ratio;
      for (int k = 0; k < 2; ++k) {
        // Rayleigh / Hellmann-Feynman for this self-adjoint problem: omega^2 = (c_s^2 S +
        // c_f^2 P) / T with S, P, T >= 0 the shell strain, fluid compression and kinetic
        // energies of the mode, so d(omega^2)/d(c_s^2) = S/T lies in [0, omega^2 / c_s^2]:
        // each branch F(gamma) = omega R / c_f increases, with slope at most F / gamma. A
        // missed root (jump up a branch) or a spurious one (jump down) violates one of these.
        const double slope = (r.filled[k] - p.filled[k]) / dg;
        EXPECT_GT(slope, 0.0) << "branch " << k + 1 << " at " << r.sound_speed_ratio;
        EXPECT_LE(slope, r.filled[k] / p.sound_speed_ratio)
            << "branch " << k + 1 << " at " << r.sound_speed_ratio;
        max_slope[k] = std::max(max_slope[k], slope);
      }
    }
  }
  std::printf("Fig. 6 sweep: max slope d(omega R/c_f)/d(c_s/c_f) = %.4f (branch 1), %.4f "
              "(branch 2); vacuo vs independent roots: worst rel. diff %.1e\n",
              max_slope[0], max_slope[1], worst_vacuo);
  // The filled branches at three rows against the roots of the independent 3x3 boundary-value
  // determinant (R = 50, h = 10, rho_s = 11.25, rho_f = 1, c_f = 1/sqrt 3).
  const double cf = 1.0 / std::sqrt(3.0);
  for (std::size_t i : {std::size_t{0}, rows.size() / 2, rows.size() - 1}) {
    const oracle::Shell shell{50.0, 10.0, rows[i].young_modulus, 11.25};
    const std::vector<double> w = oracle::roots(
        [&](double x) { return oracle::filled_determinant(x, shell, 1.0, cf); }, 1e-4, 1e-4, 2);
    ASSERT_EQ(w.size(), 2u);
    for (int k = 0; k < 2; ++k) {
      const double expected = w[k] * 50.0 / cf;
      std::printf("c_s/c_f = %.3f: filled_%d %.15f, independent %.15f (rel. diff %.1e)\n",
                  rows[i].sound_speed_ratio, k + 1, rows[i].filled[k], expected,
                  rows[i].filled[k] / expected - 1.0);
      EXPECT_NEAR(rows[i].filled[k] / expected, 1.0, 2e-14) << i << " " << k;  // measured <= 2.6e-15
    }
  }
  for (std::size_t i : {std::size_t{0}, rows.size() / 2, rows.size() - 1}) {
    std::printf("c_s/c_f = %.3f: vacuo %.6f %.6f, filled %.6f %.6f, cavity %.6f, B29 %.6f\n",
                rows[i].sound_speed_ratio, rows[i].vacuo[0], rows[i].vacuo[1],
                rows[i].filled[0], rows[i].filled[1], rows[i].rigid_cavity[0],
                rows[i].thin_shell_filled);
  }
}

TEST(FrequencyTable, BruteForceRootCountBelowSecondBranch) {
  // Independent of the scan: count sign changes of the pole-free B27 on a uniform grid of
  // 20000 points up to 1.0001 x the second root; there must be exactly two.
  const double h = 0.2;
  const double f = 11.25;
  for (double gamma = 0.5; gamma <= 3.87; gamma += 0.0337) {
    const auto roots = la::filled_dimensionless_frequencies(h, 0.25, gamma, f, 2);
    const double top = roots[1] * 1.0001;
    int changes = 0;
    double prev = la::filled_b27_residual(top * 1e-4, h, 0.25, gamma, f);
    for (int i = 2; i <= 20000; ++i) {
      const double v = la::filled_b27_residual(top * i / 20000.0, h, 0.25, gamma, f);
      if ((v > 0) != (prev > 0)) ++changes;
      prev = v;
    }
    EXPECT_EQ(changes, 2) << "c_s/c_f = " << gamma;
  }
}

TEST(FrequencyTable, CsvOutput) {
  la::BreathingTableOptions options;
  options.points = 3;
  std::ostringstream out;
  la::write_breathing_table_csv(out, la::breathing_frequency_table(options));
  const std::string text = out.str();
  EXPECT_EQ(text.substr(0, text.find('\n')),
            "cs_over_cf,young_modulus,lamb,vacuo_1,vacuo_2,filled_1,filled_2,rigid_cavity_1,"
            "rigid_cavity_2,thin_shell_filled_1");
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 4);
  // c_s/c_f = 1/sqrt 2 corresponds to E = 25/16 at rho_s = 11.25 (Sec. III A).
  EXPECT_NEAR(la::young_modulus_for_sound_speed(std::sqrt(0.5 / 3.0), 11.25), 25.0 / 16.0, 1e-14);
}
