// The mass and momentum balances of a coupling step of an oscillating shell (paper Eqs. 12, 14,
// 15): the change of the fluid's mass and momentum is what the created and destroyed nodes and
// the moving bounce-back account for, to round-off.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "fluid_test_support.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"
#include "shell_test_support.hpp"

namespace lbmlsm::fluid {
namespace {

// The shell set-up (shell_test_support.hpp) and the lattice helpers (fluid_test_support.hpp).
using namespace test;

TEST(ShellCoupling, MassAndMomentumBalanceOfOscillatingShell) {
  const Grid grid(36, 36, 36);
  auto lattice = make_lattice(Kernel::Fast, grid, 1.0, RelaxationParameters{-1.2, -0.9});
  const double D = 4.0;
  Motion m{Eigen::Vector3d(17.6, 18.3, 17.8)};
  const auto offsets = shell_offsets(9.0, 9.0 + D + 2.0);
  std::vector<double> x, v, f(3 * offsets.size());
  apply(m, offsets, x, v);
  ShellCoupling coupling(*lattice, x, D, m.centre, 0.6);
  coupling.initialize(x.data());
  test::randomise(*lattice, 41);
  Index created = 0, destroyed = 0;
  double worst_mass = 0, worst_momentum = 0, worst_rest = 0;
  for (int s = 0; s < 12; ++s) {
    const double t = s + 1.0, w = 2 * M_PI / 8.0;  // period 8 steps, amplitude 0.3 at r = 9
    m.strain = (0.3 / 9.0) * std::sin(w * t);
    m.strain_rate = (0.3 / 9.0) * w * std::cos(w * t);
    m.omega = Eigen::Vector3d(0.0, 0.002, 0.0);
    apply(m, offsets, x, v);
    const double m0 = lattice->total_mass();
    const Eigen::Vector3d p0 = lattice->total_momentum();
    const CouplingStepReport r = coupling.prepare_step(x.data(), v.data());
    created += r.created;
    destroyed += r.destroyed;
    lattice->step();
    coupling.spread_forces(f.data());
    const double m1 = lattice->total_mass();
    const Eigen::Vector3d p1 = lattice->total_momentum();
    // Mass: Δ M = created − destroyed + Σ_b −2 ρ_0 a_i e_i·v_b / c_f² (Eq. 12).
    const double mass_residual =
        (m1 - m0) - (r.created_total.mass - r.destroyed_total.mass + r.bounce_back_mass);
    // Momentum: Δ P = created − destroyed − Σ_b F̄_b − Σ_b 2 ρ_0 a_i e_i (Eqs. 14, 15).
    const Eigen::Vector3d fbar = lattice->total_boundary_force();
    const Eigen::Vector3d momentum_residual =
        (p1 - p0) - (r.created_total.momentum - r.destroyed_total.momentum - fbar -
                     r.rest_momentum);
    double force_scale = 0, rest_scale = 0, momentum_scale = 0;
    for (const BoundaryLink& l : lattice->boundary_links()) {
      force_scale += l.force.norm();
      rest_scale += 2.0 * D3Q19::a[static_cast<std::size_t>(l.direction)] *
                    (l.direction <= 6 ? 1.0 : std::sqrt(2.0));
    }
    for (Index n = 0; n < grid.size(); ++n)
      if (lattice->node_type(n) == NodeType::FLUID) momentum_scale += lattice->momentum(n).norm();
    worst_mass = std::max(worst_mass, std::abs(mass_residual) / m1);
    worst_momentum =
        std::max(worst_momentum, momentum_residual.norm() / (force_scale + momentum_scale));
    worst_rest = std::max(worst_rest, r.rest_momentum.norm() / rest_scale);
    // Node forces sum to the link forces.
    Eigen::Vector3d nodes = Eigen::Vector3d::Zero();
    for (std::size_t j = 0; j < offsets.size(); ++j) nodes += at(f, j);
    EXPECT_LT((nodes - fbar).norm(), 1e-12 * force_scale);
  }
  // Round-off of sums over the ~3000 fluid nodes (and ~19 f_i each): ~√N ε ≈ 6e-15 relative.
  // Measured: mass 6.6e-15, momentum 7.0e-16, rest-momentum sum 3.2e-17; bounds 3e-14, 5e-15,
  // 3e-16 (4.5×, 7×, 10×).
  EXPECT_LT(worst_mass, 3e-14);
  EXPECT_LT(worst_momentum, 5e-15);
  EXPECT_LT(worst_rest, 3e-16);  // Σ 2ρ0 a_i e_i vanishes for a closed region (see header)
  EXPECT_GT(created, 0);
  EXPECT_GT(destroyed, 0);
  std::printf("[ balance ] max relative residuals: mass %.2e, momentum %.2e, rest-momentum sum "
              "%.2e; created %lld, destroyed %lld\n",
              worst_mass, worst_momentum, worst_rest, static_cast<long long>(created),
              static_cast<long long>(destroyed));
}

}  // namespace
}  // namespace lbmlsm::fluid
