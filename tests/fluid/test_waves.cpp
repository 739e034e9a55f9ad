// Viscosities from wave damping (Eq. 7): the decay of a shear wave gives η, the damping of a
// sound wave gives 4η/3 + η_B, and its frequency the speed of sound c_f = 1/√3.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <vector>

#include "fluid_test_support.hpp"

namespace lbmlsm::fluid {
namespace {

using test::Kernel;
using test::make_lattice;

struct ShearCase {
  Kernel kernel;
  double shear_viscosity;
  int length;
};

class ShearWaveTest : public ::testing::TestWithParam<ShearCase> {};

TEST_P(ShearWaveTest, DecayRateIsKinematicViscosityTimesKSquared) {
  // u_y(x) = U sin(kx) in a periodic box decays as exp(−ν k² t), ν = η/ρ_0 (Eq. 7), in the
  // hydrodynamic limit k → 0. The lattice adds an O(k²) relative correction that is tiny at
  // λ = −1 but not at λ = −1/4 (η = 7/6: measured +16 % at L = 32, +3.1 % at 64, +0.74 % at
  // 128, +0.18 % at 256), so the η = 7/6 cases use L ≥ 128.
  const auto [kernel, eta, length] = GetParam();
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
  // Skip the first steps (the initial f_eq lacks the viscous stress; with λ ≠ −1 that transient
  // decays as (1+λ)^t); fit ln A(t) over ~3 e-foldings.
  const int skip = 30;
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
  const double rate = -test::fit_slope(t, log_a);
  const double expected = nu * k * k;
  const double error = std::abs(rate / expected - 1.0);
  std::printf(
      "[shear wave %s eta=%.4f L=%d] decay rate %.6e, nu k^2 = %.6e, measured eta = %.6f "
      "(rel. error %.2e)\n",
      test::kernel_label(kernel).c_str(), eta, length, rate, expected, rate / (k * k) * rho0,
      error);
  EXPECT_LT(error, 0.01);
}

INSTANTIATE_TEST_SUITE_P(Cases, ShearWaveTest,
                         ::testing::Values(ShearCase{Kernel::Reference, 1.0 / 6.0, 32},
                                           ShearCase{Kernel::Fast, 1.0 / 6.0, 32},
                                           ShearCase{Kernel::Fast, 7.0 / 6.0, 128},
                                           ShearCase{Kernel::Fast, 7.0 / 6.0, 256}),
                         [](const auto& info) {
                           return test::kernel_label(info.param.kernel) + "_eta" +
                                  std::to_string(
                                      static_cast<int>(info.param.shear_viscosity * 6 + 0.5)) +
                                  "over6_L" + std::to_string(info.param.length);
                         });

struct SoundCase {
  double bulk_viscosity;
  int length;
};

class SoundWaveTest : public ::testing::TestWithParam<SoundCase> {};

TEST_P(SoundWaveTest, DampingAndSpeedOfSound) {
  // Linearised Navier–Stokes for an isothermal gas: a mode e^{ikx + st} has
  //   s² + D k² s + c_f² k² = 0,  D = (4η/3 + η_B)/ρ,
  // so an underdamped sound wave decays at exactly Γ = D k²/2 and oscillates at
  // ω = √(c_f² k² − Γ²). We start a right-running wave with the continuity equation's
  // j = ρ_0 A (ω cos kx + Γ sin kx)/k and fit |ρ̂_k(t)| and arg ρ̂_k(t).
  const auto [eta_b, length] = GetParam();
  const double eta = 1.0 / 6.0, rho0 = 1.0, A = 1e-4;
  const Grid grid(length, 1, 1);
  const double k = 2.0 * M_PI / length;
  const double cs = std::sqrt(D3Q19::cs2);
  const double gamma = (4.0 * eta / 3.0 + eta_b) / (2.0 * rho0) * k * k;
  const double omega = std::sqrt(cs * cs * k * k - gamma * gamma);
  ASSERT_LT(gamma, 0.5 * omega);  // underdamped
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
  // Skip the stress transient (the bulk stress relaxes as (1+λ_B)^t); fit over ~1.5 e-foldings
  // of the amplitude but at least three periods.
  const RelaxationParameters r = lattice.relaxation();
  const int skip = static_cast<int>(10.0 / -std::log(std::abs(1.0 + r.lambda_bulk)) + 10.0);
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
  const double measured_cs =
      std::sqrt(measured_omega * measured_omega + measured_gamma * measured_gamma) / k;
  const double gamma_error = std::abs(measured_gamma / gamma - 1.0);
  const double cs_error = std::abs(measured_cs / cs - 1.0);
  const double measured_eta_b = 2.0 * rho0 * measured_gamma / (k * k) - 4.0 * eta / 3.0;
  std::printf(
      "[sound wave eta_B=%.4f L=%d] Gamma %.6e vs (4eta/3+eta_B)k^2/(2rho) = %.6e "
      "(rel. error %.2e, measured eta_B = %.5f); c_f %.6f vs 1/sqrt(3) = %.6f (rel. error "
      "%.2e)\n",
      eta_b, length, measured_gamma, gamma, gamma_error, measured_eta_b, measured_cs, cs, cs_error);
  EXPECT_LT(gamma_error, 0.02);
  EXPECT_LT(cs_error, 0.005);
}

INSTANTIATE_TEST_SUITE_P(Cases, SoundWaveTest,
                         ::testing::Values(SoundCase{1.0 / 9.0, 128}, SoundCase{40.0 / 6.0, 2048}),
                         [](const auto& info) {
                           return info.param.bulk_viscosity < 1.0 ? std::string("EtaB1over9")
                                                                  : std::string("EtaB40over6");
                         });

}  // namespace
}  // namespace lbmlsm::fluid
