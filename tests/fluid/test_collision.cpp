// Eqs. (2)–(6) on single nodes: equilibrium moments, conservation and stress relaxation by the
// collision, and the moment-space collision of the fast kernel against the literal formulas.
#include <gtest/gtest.h>

#include <array>
#include <random>

#include "fluid_test_support.hpp"
#include "lbmlsm/fluid/collision.hpp"

namespace lbmlsm::fluid {
namespace {

using test::random_distribution;

TEST(Equilibrium, MomentsAreDensityMomentumAndEulerStress) {
  // Eqs. (2)–(4): Σ f_eq = ρ, Σ f_eq e = ρv, Σ f_eq ee = ρ c_f² I + ρvv, to round-off.
  const double rho = 1.2;
  const Eigen::Vector3d v(0.03, -0.07, 0.11);
  std::array<double, D3Q19::Q> f{};
  equilibrium(rho, v, f.data());
  const Moments m = moments(f.data());
  EXPECT_NEAR(m.density, rho, 1e-15);
  EXPECT_LT((m.momentum - rho * v).norm(), 1e-15);
  const Eigen::Matrix3d expected =
      rho * D3Q19::cs2 * Eigen::Matrix3d::Identity() + rho * v * v.transpose();
  EXPECT_LT((m.momentum_flux - expected).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Equilibrium, WeightsAndLatticeSymmetry) {
  double sum = 0.0;
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  for (int i = 0; i < D3Q19::Q; ++i) {
    const auto& e = D3Q19::e[static_cast<std::size_t>(i)];
    const auto& o =
        D3Q19::e[static_cast<std::size_t>(D3Q19::opposite[static_cast<std::size_t>(i)])];
    EXPECT_EQ(e[0] + o[0], 0);
    EXPECT_EQ(e[1] + o[1], 0);
    EXPECT_EQ(e[2] + o[2], 0);
    const Eigen::Vector3d ev(e[0], e[1], e[2]);
    sum += D3Q19::a[static_cast<std::size_t>(i)];
    second += D3Q19::a[static_cast<std::size_t>(i)] * ev * ev.transpose();
  }
  EXPECT_NEAR(sum, 1.0, 1e-15);
  EXPECT_LT((second - D3Q19::cs2 * Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Collision, ConservesMassAndMomentumAndRelaxesStressByEquationFive) {
  std::mt19937_64 rng(7);
  const RelaxationParameters r{-0.25, -2.0 / 61.0};
  for (int trial = 0; trial < 100; ++trial) {
    const auto f = random_distribution(rng, 1.0);
    std::array<double, D3Q19::Q> post{};
    collide(f.data(), r, post.data());
    const Moments before = moments(f.data());
    const Moments after = moments(post.data());
    EXPECT_NEAR(after.density, before.density, 1e-15);
    EXPECT_LT((after.momentum - before.momentum).norm(), 1e-15);
    // Eq. (5): deviatoric Π^neq scaled by 1+λ, its trace by 1+λ_B.
    const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
    const auto neq = [&](const Moments& m) {
      return Eigen::Matrix3d(m.momentum_flux - m.density * D3Q19::cs2 * I -
                             m.momentum * m.momentum.transpose() / m.density);
    };
    const Eigen::Matrix3d n0 = neq(before), n1 = neq(after);
    const Eigen::Matrix3d dev0 = n0 - n0.trace() / 3.0 * I, dev1 = n1 - n1.trace() / 3.0 * I;
    EXPECT_LT((dev1 - (1.0 + r.lambda) * dev0).cwiseAbs().maxCoeff(), 1e-15);
    EXPECT_NEAR(n1.trace(), (1.0 + r.lambda_bulk) * n0.trace(), 1e-15);
    // Kinetic modes have eigenvalue −1 (Appendix A): f* lies in the ten-dimensional span of
    // ρ, j, Π, so Eq. (6) with λ = λ_B = 0 (keep Π^neq) reproduces it; the random input, whose
    // kinetic modes are excited, is not reproduced.
    std::array<double, D3Q19::Q> again{}, input_again{};
    collide(post.data(), RelaxationParameters{0.0, 0.0}, again.data());
    collide(f.data(), RelaxationParameters{0.0, 0.0}, input_again.data());
    double kinetic_post = 0.0, kinetic_input = 0.0;
    for (std::size_t i = 0; i < D3Q19::Q; ++i) {
      kinetic_post = std::max(kinetic_post, std::abs(again[i] - post[i]));
      kinetic_input = std::max(kinetic_input, std::abs(input_again[i] - f[i]));
    }
    EXPECT_LT(kinetic_post, 1e-15);
    EXPECT_GT(kinetic_input, 1e-4);
  }
}

}  // namespace
}  // namespace lbmlsm::fluid
