// Breathing modes of the shell in vacuo: Eqs. (17), (B3), (B22)-(B25).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "lbmlsm/analysis/breathing_mode_equations.hpp"
#include "lbmlsm/analysis/breathing_modes.hpp"
#include "lbmlsm/common/check.hpp"
#include "independent_appendix_b.hpp"

namespace la = lbmlsm::analysis;
namespace oracle = lbmlsm::analysis::oracle;

namespace {
constexpr double kNu = 0.25;
const double kPi = std::acos(-1.0);

la::ShellParameters paper_vacuo_shell() {
  // Sec. III A: R = 50, h = 10, E = 67.5, rho_s = 11.25 (lattice units), nu = 1/4.
  return {50.0, 10.0, 67.5, 11.25, 0.25};
}
}  // namespace

TEST(VacuoModes, SoundSpeedAndLambFrequency) {
  // Eq. (B3) for nu = 1/4 is sqrt(6E / 5 rho_s); Eq. (B25) Omega_0^2 = 2(1+nu)(1-2nu)/(1-nu)^2.
  EXPECT_NEAR(la::longitudinal_sound_speed(67.5, 11.25), std::sqrt(6.0 * 67.5 / (5.0 * 11.25)),
              1e-15);
  EXPECT_NEAR(la::lamb_dimensionless_frequency(kNu), std::sqrt(20.0) / 3.0, 1e-15);
  EXPECT_NEAR(la::shell_constant_s(kNu), 0.75, 1e-15);
  // Eq. (17): omega_0 = (1/R) sqrt(2E / (rho_s (1 - nu))) = 0.08 exactly for the paper's shell.
  const la::ShellParameters shell = paper_vacuo_shell();
  EXPECT_NEAR(la::lamb_frequency(shell), 0.08, 1e-16);
  for (double nu : {-0.5, 0.0, 0.1, 0.3, 0.45}) {
    la::ShellParameters s = shell;
    s.poisson_ratio = nu;
    EXPECT_NEAR(la::lamb_frequency(s), std::sqrt(2.0 * 67.5 / (11.25 * (1.0 - nu))) / 50.0, 1e-15)
        << nu;
  }
  EXPECT_NEAR(la::young_modulus_for_sound_speed(la::longitudinal_sound_speed(2.0, 3.0, 0.3), 3.0,
                                                0.3),
              2.0, 1e-14);
  la::ShellParameters bad = shell;
  bad.thickness = 100.0;
  EXPECT_THROW(la::lamb_frequency(bad), lbmlsm::Error);
  bad = shell;
  bad.poisson_ratio = 0.5;
  EXPECT_THROW(la::vacuo_breathing_frequencies(bad), lbmlsm::Error);
}

TEST(VacuoModes, B23TendsToLambAsThicknessVanishes) {
  const double W0 = la::lamb_dimensionless_frequency(kNu);
  // At h/R = 1e-3 the lowest root is Lamb's to 1e-6 relative (measured 6.9e-8).
  const double d3 = la::vacuo_dimensionless_frequencies(1e-3, kNu, 1)[0] / W0 - 1.0;
  EXPECT_GT(d3, 0.0);
  EXPECT_LT(d3, 1e-6);
  // The deviation scales like (h/R)^2 (Eq. 17): log-slope 2 to 1e-3 between h/R = 0.01 and
  // 0.02, and delta / (h/R)^2 -> 0.06944 (= 5/72 to the digits we resolve) as h/R -> 0.
  const double d01 = la::vacuo_dimensionless_frequencies(0.01, kNu, 1)[0] / W0 - 1.0;
  const double d02 = la::vacuo_dimensionless_frequencies(0.02, kNu, 1)[0] / W0 - 1.0;
  const double slope = std::log(d02 / d01) / std::log(2.0);
  std::printf("B23 vs Lamb: delta(1e-3) = %.6e, delta(0.01) = %.6e, delta/h^2 = %.7f, %.7f, "
              "slope = %.6f\n",
              d3, d01, d3 / 1e-6, d01 / 1e-4, slope);
  EXPECT_NEAR(slope, 2.0, 1e-3);
  EXPECT_NEAR(d01 / 1e-4, 5.0 / 72.0, 1e-5);
  EXPECT_NEAR(d3 / 1e-6, 5.0 / 72.0, 1e-6);
}

// The lowest roots Omega = omega R / c_s of the free shell's boundary-value determinant, from
// the independent oracle (std::sph_bessel, bisection; independent_appendix_b.hpp).
std::vector<double> independent_vacuo_roots(double h_hat, int count) {
  const oracle::Shell shell{1.0, h_hat, 2.5, 1.0};
  const double cs = oracle::elastic(shell).cs;
  std::vector<double> W = oracle::roots(
      [&](double w) { return oracle::vacuo_determinant(w, shell); }, 0.01 * cs, 2e-3 * cs, count);
  for (double& x : W) x /= cs;
  return W;
}

TEST(VacuoModes, PaperStatementAtHalfThickness) {
  // Sec. III A: "a relative increase in omega_0 of only 1.6 % for h/R = 0.5 [as obtained from
  // Eq. (B23) for nu = 1/4]". Our root of B23 gives 1.5507 %, which rounds to the paper's 1.6 %.
  // Oracle: the independent boundary-value root, and Omega_0 = sqrt(20)/3 (B25 at nu = 1/4).
  const double W0 = std::sqrt(20.0) / 3.0;
  const double W = la::vacuo_dimensionless_frequencies(0.5, kNu, 1)[0];
  const double W_ind = independent_vacuo_roots(0.5, 1)[0];
  const double increase = W_ind / W0 - 1.0;
  std::printf("h/R = 0.5: Omega = %.15f (independent %.15f, rel. diff %.1e), Omega_0 = %.12f, "
              "increase = %.5f %%\n",
              W, W_ind, W / W_ind - 1.0, W0, 100.0 * increase);
  // Both roots are bracketed to machine precision; measured rel. diff 3e-16 here, <= 1.9e-15
  // in PaperParameters: tolerance 1e-14.
  EXPECT_NEAR(W / W_ind, 1.0, 1e-14);
  EXPECT_GE(increase, 0.0155);  // rounds to 1.6 %
  EXPECT_LT(increase, 0.0165);
}

TEST(VacuoModes, B22AndB23HaveTheSameRoots) {
  for (double h : {0.01, 0.2, 0.5, 1.0, 1.5, 1.9}) {
    const auto roots = la::vacuo_dimensionless_frequencies(h, kNu, 3);
    for (double W : roots) {
      // Refined to 1e-12: g changes sign across [W (1 - 1e-12), W (1 + 1e-12)].
      const double lo = la::vacuo_b23_residual(W * (1.0 - 1e-12), h, kNu);
      const double hi = la::vacuo_b23_residual(W * (1.0 + 1e-12), h, kNu);
      EXPECT_LT(lo * hi, 0.0) << "h/R = " << h << ", Omega = " << W;
      // B22 (with j and y) changes sign across the same bracket.
      const double lo22 = la::vacuo_b22_residual(W * (1.0 - 1e-12), h, kNu);
      const double hi22 = la::vacuo_b22_residual(W * (1.0 + 1e-12), h, kNu);
      EXPECT_LT(lo22 * hi22, 0.0) << "h/R = " << h << ", Omega = " << W;
    }
    // And the 2x2 boundary-value determinant in physical units (R = 50, c_s = 1) has the same
    // roots, found by its own scan, to 1e-12.
    la::ShellParameters shell{50.0, 50.0 * h, la::young_modulus_for_sound_speed(1.0, 2.0), 2.0,
                              kNu};
    const double to_omega = 1.0 / 50.0;
    for (double W : roots) {
      const double w = W * to_omega;
      const double lo = la::vacuo_boundary_determinant(w * (1.0 - 1e-12), shell);
      const double hi = la::vacuo_boundary_determinant(w * (1.0 + 1e-12), shell);
      EXPECT_LT(lo * hi, 0.0) << "h/R = " << h << ", Omega = " << W;
    }
  }
  // The algebraic identity behind B22 -> B23: D22 = -g / (alpha^2 beta^2), with D22 evaluated
  // from std::sph_bessel / std::sph_neumann (independent of our closed forms), to 1e-11.
  const double s = la::shell_constant_s(kNu);
  for (double h : {0.1, 0.7, 1.6}) {
    for (double W = 0.3; W < 40.0; W *= 1.37) {
      const double alpha = W * (1.0 + h / 2.0);
      const double beta = W * (1.0 - h / 2.0);
      auto jj = [&](double x) { return s * x * std::sph_bessel(0, x) - std::sph_bessel(1, x); };
      auto yy = [&](double x) {
        return s * x * std::sph_neumann(0, x) - std::sph_neumann(1, x);
      };
      const double d22 = jj(alpha) * yy(beta) - yy(alpha) * jj(beta);
      const double g = la::vacuo_b23_residual(W, h, kNu);
      const double scale = (1.0 + s * alpha * alpha) * (1.0 + s * beta * beta) / (alpha * alpha * beta * beta);
      EXPECT_NEAR(d22, -g / (alpha * alpha * beta * beta), 1e-11 * scale) << h << " " << W;
      EXPECT_NEAR(la::vacuo_b22_residual(W, h, kNu), d22, 1e-11 * scale) << h << " " << W;
    }
  }
}

TEST(VacuoModes, SecondBranchIsTheThicknessModeProportionalToRoverH) {
  // Omega_2 h/R -> pi: omega_2 ~ pi c_s / h, i.e. proportional to R/h (Appendix B).
  double previous = 0.0;
  for (double h : {0.1, 0.01, 1e-3}) {
    const double W2 = la::vacuo_dimensionless_frequencies(h, kNu, 2)[1];
    const double ratio = W2 * h / kPi;
    std::printf("h/R = %g: Omega_2 = %.10f, Omega_2 h / (pi R) = %.10f\n", h, W2, ratio);
    if (previous != 0.0) {
      EXPECT_LT(std::abs(ratio - 1.0), std::abs(previous - 1.0));
    }
    previous = ratio;
  }
  EXPECT_NEAR(previous, 1.0, 1e-6);
}

TEST(VacuoModes, PaperParameters) {
  // R = 50, h = 10, E = 67.5, rho_s = 11.25: Lamb omega_0 = 0.08; B23 is 0.2734 % higher.
  const la::ShellParameters shell = paper_vacuo_shell();
  const auto w = la::vacuo_breathing_frequencies(shell, 2);
  const double lamb = la::lamb_frequency(shell);
  std::printf("paper in vacuo: omega(B23) = %.12f, %.12f; Lamb (B25/Eq. 17) = %.12f; "
              "ratio - 1 = %.6e\n",
              w[0], w[1], lamb, w[0] / lamb - 1.0);
  // Oracle: the roots of the independent 2x2 boundary-value determinant in physical units, and
  // Lamb's omega_0 = 0.08 exactly (Eq. 17: sqrt(2 67.5 / (11.25 0.75)) / 50 = 4/50).
  const oracle::Shell shell_ind{50.0, 10.0, 67.5, 11.25};
  const std::vector<double> w_ind = oracle::roots(
      [&](double x) { return oracle::vacuo_determinant(x, shell_ind); }, 1e-3, 2e-4, 2);
  ASSERT_EQ(w_ind.size(), 2u);
  std::printf("  independent: %.15f, %.15f (rel. diff %.1e, %.1e); B23/Lamb - 1 = %.6e\n",
              w_ind[0], w_ind[1], w[0] / w_ind[0] - 1.0, w[1] / w_ind[1] - 1.0,
              w_ind[0] / 0.08 - 1.0);
  for (int k = 0; k < 2; ++k) EXPECT_NEAR(w[k] / w_ind[k], 1.0, 1e-14) << k;  // measured 1.9e-15
  EXPECT_NEAR(lamb, 0.08, 1e-16);
  // B23 is 0.2734 % above Lamb at h/R = 0.2: (5/72)(h/R)^2 = 0.2778 % at leading order (see
  // B23TendsToLambAsThicknessVanishes), the rest is the (h/R)^4 term.
  EXPECT_GT(w_ind[0] / 0.08 - 1.0, 0.0);
  EXPECT_LT(w_ind[0] / 0.08 - 1.0, 5.0 / 72.0 * 0.04);
  const double cs = std::sqrt(7.2);
  EXPECT_NEAR(w[1] * 10.0 / (kPi * cs), 1.0, 0.01);  // thickness mode ~ pi c_s / h
}
