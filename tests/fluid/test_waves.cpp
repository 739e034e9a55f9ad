// Viscosities from wave damping (Eq. 7): the decay of a shear wave gives η, the damping of a
// sound wave gives 4η/3 + η_B, and its frequency the speed of sound c_f = 1/√3.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <cstdio>
#include <vector>

#include <Eigen/Eigenvalues>

#include "fluid_test_support.hpp"

namespace lbmlsm::fluid {
namespace {

using test::Kernel;
using test::make_lattice;

// The oracles below are derived by hand from the paper's equations with c_f² = 1/3 and the D3Q19
// weights written out; they share no code with lbmlsm::fluid (not D3Q19::cs2, not
// relaxation_from_viscosities), so a 1 % error there changes the measurement, not the oracle.

/// Eq. (7) solved for the eigenvalues, c_f² = 1/3: λ = −1/(3η/ρ + 1/2), λ_B = −2/(9η_B/ρ + 1).
double shear_eigenvalue(double rho, double eta) {
  return -1.0 / (3.0 * eta / rho + 0.5);
}
double bulk_eigenvalue(double rho, double eta_b) {
  return -2.0 / (9.0 * eta_b / rho + 1.0);
}

/// Exact per-step amplification factors of a linear shear wave j_y ∝ e^{ikx} on the D3Q19
/// lattice with Ladd's collision (kinetic modes relaxed to zero). After the collision only j_y
/// and S_xy = (1 + λ) Π_xy survive, f*_i = a_i (3 j_y e_iy + 9 S_xy e_ix e_iy) (Eq. 6, linear
/// in the amplitude); streaming, f_i(x, t+1) = f*_i(x − e_ix) (Eq. 1), summed over the 19
/// velocities gives, with c = cos k, s = sin k, ω = 1 + λ,
///   j_y' = (2 + c)/3 j_y − i s ω Π_xy,   Π_xy' = −(i s / 3) j_y + ω c Π_xy,
/// so g² − ((2 + c)/3 + ω c) g + ω (1 + 2c)/3 = 0. The root nearer 1 is the hydrodynamic mode:
/// expanding it, −ln g = ν k² (1 + O(k²)) with ν = (1 + ω)/(6(1 − ω)), which is Eq. (7); at
/// λ = −1 (ω = 0) g = (2 + c)/3 exactly and −ln g = ν k² (1 − k⁴/540 + …). Returns {g1, g2}.
std::array<double, 2> shear_amplification(double k, double lambda) {
  const double c = std::cos(k), w = 1.0 + lambda;
  const double b = (2.0 + c) / 3.0 + w * c, d = w * (1.0 + 2.0 * c) / 3.0;
  const double root = std::sqrt(b * b - 4.0 * d);  // > 0 for λ ∈ (−2, 0), small k
  const double g1 = 0.5 * (b + root);
  return {g1, d / g1};
}

struct ShearResult {
  double rate;          // measured −d ln A / dt
  double lattice_rate;  // −ln g1, the exact linear lattice rate
  double nu_k2;         // ν k², Eq. (7)
};

ShearResult measure_shear_wave(Kernel kernel, double eta, int length) {
  // u_y(x) = U sin(kx) in a periodic box decays as exp(−ν k² t), ν = η/ρ_0 (Eq. 7), in the
  // hydrodynamic limit; at finite k exactly as g1^t (shear_amplification).
  const Grid grid(length, 4, 4);
  const double rho0 = 1.0, U = 1e-4;
  const double k = 2.0 * M_PI / length;
  const double nu = eta / rho0;
  auto lattice =
      make_lattice(kernel, grid, rho0, relaxation_from_viscosities(rho0, eta, 1.0 / 9.0));
  for (Index n = 0; n < grid.size(); ++n) {
    const double x = grid.coordinates(n)[0];
    lattice->set_equilibrium(n, rho0, Eigen::Vector3d(0.0, U * std::sin(k * x), 0.0));
  }
  const auto amplitude = [&] {  // sine projection of j_y, averaged over y and z
    double sum = 0.0;
    for (Index n = 0; n < grid.size(); ++n) {
      sum += lattice->momentum(n).y() * std::sin(k * grid.coordinates(n)[0]);
    }
    return 2.0 * sum / static_cast<double>(grid.size());
  };
  const auto [g1, g2] = shear_amplification(k, shear_eigenvalue(rho0, eta));
  // The initial f_eq lacks the viscous stress, which excites the second root g2 (≈ 1 + λ):
  // skip until |g2/g1|^t < 1e-12, then fit ln A(t) over ~3 e-foldings.
  const int skip = 1 + static_cast<int>(std::log(1e-12) / std::log(std::max(std::abs(g2 / g1), 1e-3)));
  const int steps = static_cast<int>(3.0 / (nu * k * k));
  std::vector<double> t, log_a;
  const int sample = std::max(1, steps / 200);
  for (int s = 1; s <= skip + steps; ++s) {
    lattice->step();
    if (s > skip && s % sample == 0) {
      t.push_back(s);
      log_a.push_back(std::log(amplitude()));
    }
  }
  const ShearResult r{-test::fit_slope(t, log_a), -std::log(g1), nu * k * k};
  std::printf(
      "[shear wave %s eta=%.4f L=%d] decay rate %.9e; exact lattice -ln g1 = %.9e (rel. error "
      "%.2e); nu k^2 = %.9e (lattice/continuum - 1 = %.3e)\n",
      test::kernel_label(kernel).c_str(), eta, length, r.rate, r.lattice_rate,
      r.rate / r.lattice_rate - 1.0, r.nu_k2, r.lattice_rate / r.nu_k2 - 1.0);
  return r;
}

// Tolerance of the measured rate against the exact lattice rate: the fit sees a pure exponential
// up to the O(U²) = 1e-8 nonlinearity (j_y is odd in U, so the first correction is relative
// O(U²)) and round-off; measured ≤ 1e-7 (see the printed errors). A 1 % error in λ(η)
// changes the rate by ≥ 1 % (measured: 2.0 % at λ = −1, 1.15 % at λ = −1/4).
constexpr double kShearTolerance = 5e-11;

struct ShearCase {
  Kernel kernel;
  double shear_viscosity;
  int length;
};

class ShearWaveTest : public ::testing::TestWithParam<ShearCase> {};

TEST_P(ShearWaveTest, DecayRateIsKinematicViscosityTimesKSquared) {
  const auto [kernel, eta, length] = GetParam();
  const ShearResult r = measure_shear_wave(kernel, eta, length);
  EXPECT_LT(std::abs(r.rate / r.lattice_rate - 1.0), kShearTolerance);
  // At λ = −1 the lattice rate is ν k² (1 − k⁴/540 + O(k⁶)): 2.76e-6 low at L = 32, of which
  // the O(k⁶) remainder is 9.5e-9 (from the exact −ln((2 + cos k)/3)); bound 3e-8.
  const double k = 2.0 * M_PI / length;
  EXPECT_NEAR(r.rate / r.nu_k2 - 1.0, -std::pow(k, 4) / 540.0, 3e-8);
}

INSTANTIATE_TEST_SUITE_P(Cases, ShearWaveTest,
                         ::testing::Values(ShearCase{Kernel::Reference, 1.0 / 6.0, 32},
                                           ShearCase{Kernel::Fast, 1.0 / 6.0, 32}),
                         [](const auto& info) {
                           return test::kernel_label(info.param.kernel) + "_eta" +
                                  std::to_string(
                                      static_cast<int>(info.param.shear_viscosity * 6 + 0.5)) +
                                  "over6_L" + std::to_string(info.param.length);
                         });

TEST(ShearWave, AtEtaSevenSixthsTheErrorFallsLikeKSquared) {
  // At λ = −1/4 (η = 7/6) the lattice rate is ν k² (1 + c k² + O(k⁴)) with c ≠ 0: the relative
  // error is 0.74 % at L = 128 and 0.18 % at L = 256 (16 % at L = 32). Each measured rate must
  // equal the exact lattice rate, and the error must fall as k², i.e. by 4 per doubling of L
  // (the exact dispersion gives the order p = log2(e_128/e_256) = 2.018; the O(k⁴) term is the
  // 0.018). A 1 % error in λ shifts both errors by ~1.3 % (absolute), which the first check catches.
  const double eta = 7.0 / 6.0;
  const ShearResult coarse = measure_shear_wave(Kernel::Fast, eta, 128);
  const ShearResult fine = measure_shear_wave(Kernel::Fast, eta, 256);
  EXPECT_LT(std::abs(coarse.rate / coarse.lattice_rate - 1.0), kShearTolerance);
  EXPECT_LT(std::abs(fine.rate / fine.lattice_rate - 1.0), kShearTolerance);
  const double e_coarse = coarse.rate / coarse.nu_k2 - 1.0, e_fine = fine.rate / fine.nu_k2 - 1.0;
  const double order = std::log2(e_coarse / e_fine);
  std::printf("[shear wave eta=7/6] relative errors %.4e (L=128), %.4e (L=256): order %.4f\n",
              e_coarse, e_fine, order);
  EXPECT_GT(e_fine, 0.0);
  EXPECT_NEAR(order, 2.0, 0.05);
}

/// Exact per-step amplification factor of the right-running linear sound wave ρ ∝ e^{ikx} on
/// the D3Q19 lattice with Ladd's collision. The state before a collision is (ρ, j_x, Π_xx, Π_yy =
/// Π_zz); with n = Π − ρ/3 (Eq. 4, c_f² = 1/3), ω = 1 + λ, ω_B = 1 + λ_B, Eq. (5) gives
///   S_xx = ω (n_xx − t) + ω_B t,  S_r = ω (n_yy − t) + ω_B t,  t = (n_xx + 2 n_yy)/3,
/// and Eq. (6) f*_i = a_i (A + 3 j_x e_ix + (9/2)(S_xx e_ix² + S_r (e_iy² + e_iz²))) with
/// A = ρ − (3/2)(S_xx + 2 S_r). Streaming, f_i(x, t+1) = f*_i(x − e_ix), summed over the three
/// planes e_ix = 0, ±1 of D3Q19 (c = cos k, s = sin k, B = A/6 + (3/4) S_xx + S_r/2):
///   ρ'    = (2 + c)/3 A + (3c/2) S_xx + (2 + c) S_r − i s j_x
///   j_x'  = −2 i s B + c j_x
///   Π_xx' = 2 c B − i s j_x
///   Π_yy' = (2 + c)/9 A + (c/2) S_xx + (3 + c)/2 S_r − (i s / 3) j_x.
/// Of the four eigenvalues the two of largest modulus are the sound waves; ρ̂_k ∝ g^t with
/// Im g < 0 for the right-running one. As k → 0, −ln g → Γ + iω with Γ = (4η/3 + η_B) k²/(2ρ)
/// and ω → k/√3 (the continuum values the test prints next to them).
std::complex<double> sound_amplification(double k, double lambda, double lambda_b) {
  using C = std::complex<double>;
  const C i(0.0, 1.0);
  const double c = std::cos(k), s = std::sin(k), w = 1.0 + lambda, wb = 1.0 + lambda_b;
  const auto map = [&](const Eigen::Vector4cd& v) {
    const C rho = v[0], j = v[1];
    const C nxx = v[2] - rho / 3.0, nyy = v[3] - rho / 3.0;
    const C tr = (nxx + 2.0 * nyy) / 3.0;
    const C sxx = w * (nxx - tr) + wb * tr, sr = w * (nyy - tr) + wb * tr;
    const C A = rho - 1.5 * (sxx + 2.0 * sr);
    const C B = A / 6.0 + 0.75 * sxx + 0.5 * sr;
    Eigen::Vector4cd out;
    out[0] = (2.0 + c) / 3.0 * A + 1.5 * c * sxx + (2.0 + c) * sr - i * s * j;
    out[1] = -2.0 * i * s * B + c * j;
    out[2] = 2.0 * c * B - i * s * j;
    out[3] = (2.0 + c) / 9.0 * A + 0.5 * c * sxx + 0.5 * (3.0 + c) * sr - i * s / 3.0 * j;
    return out;
  };
  Eigen::Matrix4cd m;
  for (int col = 0; col < 4; ++col) m.col(col) = map(Eigen::Vector4cd::Unit(col));
  const Eigen::ComplexEigenSolver<Eigen::Matrix4cd> solver(m);
  C best(0.0, 0.0);
  for (int e = 0; e < 4; ++e) {
    const C g = solver.eigenvalues()[e];
    if (g.imag() < 0.0 && std::abs(g) > std::abs(best)) best = g;
  }
  return best;
}

struct SoundCase {
  double bulk_viscosity;
  int length;
};

class SoundWaveTest : public ::testing::TestWithParam<SoundCase> {};

TEST_P(SoundWaveTest, DampingAndSpeedOfSound) {
  // Linearised Navier–Stokes for an isothermal gas: a mode e^{ikx + st} has
  //   s² + D k² s + c_f² k² = 0,  D = (4η/3 + η_B)/ρ,
  // so an underdamped sound wave decays at Γ = D k²/2 and oscillates at ω = √(c_f² k² − Γ²).
  // We start a right-running wave with the continuity equation's j = ρ_0 A (ω cos kx +
  // Γ sin kx)/k and fit |ρ̂_k(t)| and arg ρ̂_k(t); the lattice's exact Γ and ω at this k are
  // those of sound_amplification(), which the fit must reproduce.
  const auto [eta_b, length] = GetParam();
  const double eta = 1.0 / 6.0, rho0 = 1.0, A = 1e-4;
  const Grid grid(length, 1, 1);
  const double k = 2.0 * M_PI / length;
  const double cs = 1.0 / std::sqrt(3.0);  // c_f, written out (not D3Q19::cs2)
  const double gamma = (4.0 * eta / 3.0 + eta_b) / (2.0 * rho0) * k * k;
  const double omega = std::sqrt(cs * cs * k * k - gamma * gamma);
  ASSERT_LT(gamma, 0.5 * omega);  // underdamped
  const std::complex<double> g =
      sound_amplification(k, shear_eigenvalue(rho0, eta), bulk_eigenvalue(rho0, eta_b));
  const double lattice_gamma = -std::log(std::abs(g)), lattice_omega = -std::arg(g);
  FastFluidLattice lattice(grid, rho0, relaxation_from_viscosities(rho0, eta, eta_b));
  for (Index n = 0; n < grid.size(); ++n) {
    const double x = grid.coordinates(n)[0];
    const double drho = rho0 * A * std::cos(k * x);
    const double j = rho0 * A * (omega * std::cos(k * x) + gamma * std::sin(k * x)) / k;
    lattice.set_equilibrium(n, rho0 + drho, Eigen::Vector3d(j / (rho0 + drho), 0.0, 0.0));
  }
  const auto mode = [&] {  // ρ̂_k = (2/N) Σ δρ e^{−ikx} ≈ A e^{−Γt} e^{−iωt}
    std::complex<double> z = 0.0;
    for (Index n = 0; n < grid.size(); ++n) {
      const double x = grid.coordinates(n)[0];
      z += (lattice.density(n) - rho0) * std::polar(1.0, -k * x);
    }
    return 2.0 * z / static_cast<double>(grid.size());
  };
  // Skip the stress transient (the bulk stress relaxes as (1+λ_B)^t, from Eq. 7 by hand); fit
  // over ~1.5 e-foldings of the amplitude but at least three periods.
  const double wb = 1.0 + bulk_eigenvalue(rho0, eta_b);
  const int skip = static_cast<int>(10.0 / -std::log(std::abs(wb)) + 10.0);
  const int steps = static_cast<int>(std::max(1.5 / gamma, 3.0 * 2.0 * M_PI / omega));
  std::vector<double> t, log_abs, phase;
  double unwrapped = 0.0, previous = 0.0;
  const int sample = std::max(1, steps / 400);
  for (int s = 1; s <= skip + steps; ++s) {
    lattice.step();
    if (s <= skip || s % sample != 0) continue;
    const std::complex<double> z = mode();
    const double arg = std::arg(z);
    if (!phase.empty()) {
      double d = arg - previous;
      while (d > M_PI) d -= 2.0 * M_PI;
      while (d < -M_PI) d += 2.0 * M_PI;
      unwrapped += d;
    } else {
      unwrapped = arg;
    }
    previous = arg;
    t.push_back(s);
    log_abs.push_back(std::log(std::abs(z)));
    phase.push_back(unwrapped);
  }
  const double measured_gamma = -test::fit_slope(t, log_abs);
  const double measured_omega = -test::fit_slope(t, phase);
  const double gamma_error = measured_gamma / lattice_gamma - 1.0;
  const double omega_error = measured_omega / lattice_omega - 1.0;
  const double measured_eta_b = 2.0 * rho0 * measured_gamma / (k * k) - 4.0 * eta / 3.0;
  std::printf(
      "[sound wave eta_B=%.4f L=%d] Gamma %.9e vs exact lattice %.9e (rel. error %.2e); "
      "omega %.9e vs exact lattice %.9e (rel. error %.2e); lattice vs continuum: Gamma %+.2e, "
      "omega %+.2e; measured eta_B = %.6f, c_f = %.6f\n",
      eta_b, length, measured_gamma, lattice_gamma, gamma_error, measured_omega, lattice_omega,
      omega_error, lattice_gamma / gamma - 1.0, lattice_omega / omega - 1.0, measured_eta_b,
      std::sqrt(measured_omega * measured_omega + measured_gamma * measured_gamma) / k);
  // The fit sees the lattice's sound wave plus what the continuum initial state also excites (a
  // small left-running wave, which makes |ρ̂_k| beat at 2ω, and the bulk-stress transient):
  // measured Γ errors 1.1e-6 (η_B = 1/9) and 2.1e-5 (η_B = 40/6), ω errors 9e-10 and 5e-8.
  // Bounds 1e-4 and 5e-7 (5× and 10× the worst). A 1 % error in λ_B(η_B) moves Γ by 0.65 %
  // (η_B = 1/9) and 0.98 % (η_B = 40/6, where η_B is 97 % of 4η/3 + η_B); a 1 % error in
  // c_f² moves ω by 0.5 %.
  EXPECT_LT(std::abs(gamma_error), 1e-4);
  EXPECT_LT(std::abs(omega_error), 5e-7);
}

INSTANTIATE_TEST_SUITE_P(Cases, SoundWaveTest,
                         ::testing::Values(SoundCase{1.0 / 9.0, 128}, SoundCase{40.0 / 6.0, 2048}),
                         [](const auto& info) {
                           return info.param.bulk_viscosity < 1.0 ? std::string("EtaB1over9")
                                                                  : std::string("EtaB40over6");
                         });

}  // namespace
}  // namespace lbmlsm::fluid
