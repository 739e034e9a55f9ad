// Breathing modes of the fluid-filled shell: Eqs. (B26)-(B30).
#include <gtest/gtest.h>

#include <algorithm>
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
const double kCf = 1.0 / std::sqrt(3.0);

la::ShellParameters paper_filled_shell() {
  // Sec. III A, Fig. 5: R = 50, h = 10, E = 25/16, rho_s = 11.25 (c_s/c_f = 1/sqrt 2), rho_f = 1.
  return {50.0, 10.0, 25.0 / 16.0, 11.25, 0.25};
}

double relative(double a, double b) { return std::abs(a - b) / std::abs(b); }
}  // namespace

TEST(FilledModes, PaperShellBothFormulationsAgree) {
  const la::ShellParameters shell = paper_filled_shell();
  const double cs = la::longitudinal_sound_speed(shell.young_modulus, shell.density);
  EXPECT_NEAR(cs / kCf, 1.0 / std::sqrt(2.0), 1e-15);
  const auto b27 = la::filled_breathing_frequencies(shell, 1.0, kCf, 2);
  const auto bvp = la::filled_breathing_frequencies(shell, 1.0, kCf, 2,
                                                    la::FilledFormulation::boundary_value_determinant);
  const double lamb = la::lamb_frequency(shell);
  const auto vacuo = la::vacuo_breathing_frequencies(shell, 1);
  std::printf("paper filled shell: omega(B27) = %.14f, %.14f\n", b27[0], b27[1]);
  std::printf("                    omega(3x3)  = %.14f, %.14f\n", bvp[0], bvp[1]);
  std::printf("  omega R/c_f = %.10f, %.10f; in vacuo B23 %.10f, Lamb %.10f, thin B29 %.10f\n",
              b27[0] * 50 / kCf, b27[1] * 50 / kCf, vacuo[0], lamb,
              la::thin_shell_filled_frequency(shell, 1.0, kCf));
  // Pole-free B27 vs the library's 3x3 determinant: both roots to machine precision (measured
  // <= 4.3e-15 over the sweep below): 2e-14.
  for (int k = 0; k < 2; ++k) EXPECT_LT(relative(bvp[k], b27[k]), 2e-14) << k;
  // And against the independent oracle (std::sph_bessel 3x3 determinant, bisection): the
  // paper-shell values quoted in docs/validation.md, omega = 0.017418 and 0.057878.
  const oracle::Shell ind{50.0, 10.0, 25.0 / 16.0, 11.25};
  const auto w_ind = oracle::roots(
      [&](double x) { return oracle::filled_determinant(x, ind, 1.0, kCf); }, 1e-4, 1e-4, 2);
  ASSERT_EQ(w_ind.size(), 2u);
  std::printf("  independent 3x3: %.14f, %.14f\n", w_ind[0], w_ind[1]);
  for (int k = 0; k < 2; ++k) EXPECT_LT(relative(b27[k], w_ind[k]), 2e-14) << k;
  // The printed (tan) form of B27 changes sign across each root too (no spurious roots).
  const double h = 0.2;
  const double gamma = cs / kCf;
  for (double w : b27) {
    const double W = w * 50.0 / cs;
    const double lo = la::filled_b27_tan_form(W * (1 - 1e-9), h, kNu, gamma, 11.25);
    const double hi = la::filled_b27_tan_form(W * (1 + 1e-9), h, kNu, gamma, 11.25);
    EXPECT_LT(lo * hi, 0.0) << W;
  }
}

TEST(FilledModes, FormulationsAgreeOverASweep) {
  // Pole-free B27 and the 3x3 determinant of (B17 at a, B17 at b, B19): lowest four roots to
  // 2e-14 relative (measured worst 4.3e-15) over soft/stiff shells, light/heavy fluids,
  // thin/thick shells.
  double worst = 0.0;
  for (double h : {1.0, 10.0, 40.0}) {
    for (double ratio : {0.3, 1.0 / std::sqrt(2.0), 2.45, 3.87, 12.0}) {
      for (double rho_f : {0.01, 1.0, 30.0}) {
        la::ShellParameters shell{50.0, h, la::young_modulus_for_sound_speed(ratio * kCf, 11.25),
                                  11.25, kNu};
        const auto a = la::filled_breathing_frequencies(shell, rho_f, kCf, 4);
        const auto b = la::filled_breathing_frequencies(
            shell, rho_f, kCf, 4, la::FilledFormulation::boundary_value_determinant);
        for (int k = 0; k < 4; ++k) {
          worst = std::max(worst, relative(b[k], a[k]));
          EXPECT_LT(relative(b[k], a[k]), 2e-14)  // ~5x the measured worst, 4.3e-15
              << "h = " << h << " c_s/c_f = " << ratio << " rho_f = " << rho_f << " k = " << k;
        }
      }
    }
  }
  std::printf("B27 vs 3x3 determinant, worst relative difference over the sweep: %.3e\n", worst);
}

TEST(FilledModes, B27TendsToThinShellB29) {
  // The thin-shell limit of B29 keeps the mass ratio q = rho_f R / (rho_s h) (the shell's mass
  // per area) and the membrane stiffness (c_s) fixed while h -> 0: rho_s h and E h constant,
  // here at the values of the paper's filled shell (h = 10: rho_s = 11.25, E = 25/16, q = 4/9).
  // Then the B29 root is independent of h and the lowest root of B27 converges to it at first
  // order in h/R: measured orders between successive halvings 0.49, 0.84, 0.93, 0.97, 0.99,
  // i.e. rel. diff ~ 0.083 h/R asymptotically.
  double previous = 0.0;
  double order = 0.0;
  double w29_first = 0.0;
  for (double h : {10.0, 5.0, 2.5, 1.25, 0.625, 0.3125}) {
    la::ShellParameters shell = paper_filled_shell();
    shell.thickness = h;
    shell.density = 11.25 * 10.0 / h;
    shell.young_modulus = 25.0 / 16.0 * 10.0 / h;
    const double w27 = la::filled_breathing_frequencies(shell, 1.0, kCf, 1)[0];
    const double w29 = la::thin_shell_filled_frequency(shell, 1.0, kCf);
    if (w29_first == 0.0) w29_first = w29;
    EXPECT_NEAR(w29, w29_first, 1e-15);
    const double d = relative(w27, w29);
    if (previous > 0.0) order = std::log(previous / d) / std::log(2.0);
    std::printf("h/R = %.5f (q = 4/9): omega B27 = %.12f, B29 = %.12f, rel. diff = %.4e, "
                "order = %.3f\n",
                h / 50.0, w27, w29, d, order);
    if (previous > 0.0) {
      EXPECT_LT(d, previous);
      if (h < 1.0) {  // asymptotic regime, h/R <= 0.0125
        EXPECT_NEAR(order, 1.0, 0.05);
      }
    }
    previous = d;
  }
  // The last difference (h/R = 0.00625, rel. diff / (h/R) = 0.0835) recomputed from the
  // independent oracle: the root of its 3x3 determinant and of its own B29, both by bisection.
  {
    oracle::Shell ind{50.0, 0.3125, 25.0 / 16.0 * 10.0 / 0.3125, 11.25 * 10.0 / 0.3125};
    const double w27 = oracle::roots(
        [&](double x) { return oracle::filled_determinant(x, ind, 1.0, kCf); }, 1e-4, 1e-4, 1)[0];
    const double w29 =
        oracle::roots([&](double x) { return oracle::b29(x, ind, 1.0, kCf); }, 1e-4, 1e-4, 1)[0];
    const double d_ind = relative(w27, w29);
    std::printf("independent at h/R = 0.00625: B27 %.15f, B29 %.15f, rel. diff %.6e (%.5f h/R)\n",
                w27, w29, d_ind, d_ind / (0.3125 / 50.0));
    // Roots to ~1e-15 relative, so the difference (5.2e-4) to ~2e-15 absolute: 1e-13.
    EXPECT_NEAR(previous, d_ind, 1e-13);
  }
  EXPECT_LT(previous, 1e-3);
  // At fixed E and rho_s instead (q grows like 1/h), the difference also vanishes but not as
  // a clean power: the limit itself moves (towards the pressure-release sphere j0(omega R/c_f)
  // = 0 as q -> infinity). Recorded, with a loose check only.
  double d_first = 0.0;
  double d_last = 0.0;
  for (double h : {10.0, 5.0, 2.5, 1.25, 0.625, 0.3125, 0.15625}) {
    la::ShellParameters shell = paper_filled_shell();
    shell.thickness = h;
    const double w27 = la::filled_breathing_frequencies(shell, 1.0, kCf, 1)[0];
    const double w29 = la::thin_shell_filled_frequency(shell, 1.0, kCf);
    const double d = relative(w27, w29);
    std::printf("h/R = %.5f (fixed E, rho_s): omega B27 = %.12f, B29 = %.12f, rel. diff = %.4e\n",
                h / 50.0, w27, w29, d);
    if (d_first == 0.0) d_first = d;
    d_last = d;
  }
  EXPECT_LT(d_last, 0.5 * d_first);
}

TEST(FilledModes, LightFluidTendsToVacuoPlusRigidCavity) {
  // rho_f -> 0 (f = rho_s/rho_f -> infinity): the filled spectrum tends to the union of the
  // in-vacuo roots (B23) and the rigid-cavity roots j1(omega b / c_f) = 0 (B30, radius b):
  // a massless fluid cannot move the shell, and the shell looks rigid to the light fluid.
  const double h = 0.2;
  const double gamma = 1.0 / std::sqrt(2.0);
  const double b_hat = 1.0 - h / 2.0;
  std::vector<double> expected = la::vacuo_dimensionless_frequencies(h, kNu, 2);
  for (double x : la::spherical_j1_zeros(3)) expected.push_back(x / (gamma * b_hat));
  std::sort(expected.begin(), expected.end());
  expected.resize(4);
  double previous = 0.0;
  for (double f : {1e2, 1e4, 1e6}) {
    const auto roots = la::filled_dimensionless_frequencies(h, kNu, gamma, f, 4);
    double worst = 0.0;
    for (int k = 0; k < 4; ++k) worst = std::max(worst, relative(roots[k], expected[k]));
    std::printf("f = %.0e: Omega = %.10f %.10f %.10f %.10f, worst rel. diff = %.3e\n", f,
                roots[0], roots[1], roots[2], roots[3], worst);
    EXPECT_LT(worst, 10.0 / f);  // O(rho_f / rho_s)
    if (previous > 0.0) {
      EXPECT_NEAR(previous / worst, 100.0, 10.0);  // x 100 smaller per x 100 in f
    }
    previous = worst;
  }
}

TEST(FilledModes, AvoidedCrossingWithLightFluidIsResolved) {
  // At gamma = x_1 / (b^ Omega_1) the first cavity root and the in-vacuo Lamb branch coincide;
  // the light fluid couples them weakly and the two roots repel by a gap ~ (rho_f/rho_s)^(1/2),
  // far below the scan grid (step ~ 0.016 here) for large f. Both roots must still be found,
  // by both formulations, and the third root must be the next one (a brute-force count of
  // sign changes on 2e5 points agrees for f <= 1e6).
  const double h = 0.2;
  const double W1 = la::vacuo_dimensionless_frequencies(h, kNu, 1)[0];
  const double gamma = la::spherical_j1_zeros(1)[0] / ((1.0 - h / 2.0) * W1);
  const double s = la::shell_constant_s(kNu);
  const double e = 1e-6 * W1;
  const double g_prime = (la::vacuo_b23_residual(W1 + e, h, kNu) -
                          la::vacuo_b23_residual(W1 - e, h, kNu)) / (2.0 * e);
  const double K = la::filled_b27_companion(W1, h, kNu);
  const double gap_limit = 2.0 * std::sqrt(s * W1 * K / (gamma * gamma * g_prime));
  std::printf("crossing: perturbation-theory limit gap sqrt(f) = %.6f\n", gap_limit);
  for (double f : {1e2, 1e4, 1e6, 1e8, 1e10}) {
    const auto W = la::filled_dimensionless_frequencies(h, kNu, gamma, f, 3);
    const double gap = W[1] - W[0];
    std::printf("crossing, f = %.0e: Omega = %.12f %.12f %.12f, gap sqrt(f) = %.8f, "
                "(gap sqrt(f) - limit) f = %.3f\n",
                f, W[0], W[1], W[2], gap * std::sqrt(f), (gap * std::sqrt(f) - gap_limit) * f);
    // Degenerate perturbation theory at the crossing Omega* = W1 (g(W1) = 0 = j1(x1)): with
    // delta = Omega - Omega*, j1(gamma b^ Omega) = j0(x1) gamma b^ delta (j1' = j0 - 2 j1/x = j0
    // at a zero of j1) and g = g'(Omega*) delta, F = 0 reads
    //   gamma^2 f b^ j0(x1) g' delta^2 = s Omega* b^ j0(x1) K(Omega*),
    // so the two roots are Omega* +- c/sqrt(f) + O(1/f) with c^2 = s Omega* K / (gamma^2 g'),
    // and the gap is 2c/sqrt(f) + O(f^-3/2) (the O(1/f) shift is common to both roots):
    // gap sqrt(f) -> 2c = 0.96221 with an O(1/f) error (measured -0.320/f from f = 1e2 to 1e8).
    EXPECT_NEAR(gap * std::sqrt(f), gap_limit, 0.4 / f + 1e-10) << f;
    EXPECT_GT(W[2], 2.5);
    // The 3x3 determinant, in physical units (R = 50, c_f = 1/sqrt 3, rho_f = 1).
    la::ShellParameters shell{50.0, 50.0 * h, la::young_modulus_for_sound_speed(gamma * kCf, f),
                              f, kNu};
    const auto w = la::filled_breathing_frequencies(
        shell, 1.0, kCf, 3, la::FilledFormulation::boundary_value_determinant);
    const double cs = gamma * kCf;
    for (int k = 0; k < 3; ++k) EXPECT_LT(relative(w[k] * 50.0 / cs, W[k]), 1e-10) << f;
    if (f <= 1e6) {
      int changes = 0;
      const double top = W[2] * 1.0001;
      double prev = la::filled_b27_residual(top * 1e-5, h, kNu, gamma, f);
      for (int i = 2; i <= 200000; ++i) {
        const double v = la::filled_b27_residual(top * i / 200000.0, h, kNu, gamma, f);
        if ((v > 0) != (prev > 0)) ++changes;
        prev = v;
      }
      EXPECT_EQ(changes, 3) << f;
    }
  }
}

TEST(FilledModes, StiffShellTendsToRigidCavity) {
  // gamma = c_s/c_f -> infinity with c_f fixed: omega b / c_f of the lowest two roots tends to
  // the zeros of j1 (Eq. B30); the shell modes go to infinity.
  const auto x = la::spherical_j1_zeros(2);
  double previous = 1.0;
  for (double gamma : {10.0, 100.0, 1000.0}) {
    la::ShellParameters shell{50.0, 10.0, la::young_modulus_for_sound_speed(gamma * kCf, 11.25),
                              11.25, kNu};
    const auto w = la::filled_breathing_frequencies(shell, 1.0, kCf, 2);
    const double b = 45.0;
    const double d1 = relative(w[0] * b / kCf, x[0]);
    const double d2 = relative(w[1] * b / kCf, x[1]);
    std::printf("c_s/c_f = %g: omega b/c_f = %.12f, %.12f; rel. diff = %.3e, %.3e\n", gamma,
                w[0] * b / kCf, w[1] * b / kCf, d1, d2);
    EXPECT_LT(d1, 0.02 * previous);  // ~ 1/gamma^2
    EXPECT_LT(w[0] * b / kCf, x[0]);  // approached from below (the wall yields)
    previous = d1;
  }
  EXPECT_LT(previous, 1e-6);
}
