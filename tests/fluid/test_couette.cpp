// Couette flow between a fixed and a moving bounce-back wall (Eqs. 12, 14, 15): linear profile
// with the walls half-way between the last fluid and the first solid node, and wall shear
// stress η U / L.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "fluid_test_support.hpp"

namespace lbmlsm::fluid {
namespace {

using test::Kernel;
using test::make_lattice;

struct CouetteCase {
  Kernel kernel;
  double shear_viscosity;
};

class CouetteTest : public ::testing::TestWithParam<CouetteCase> {};

TEST_P(CouetteTest, LinearProfileAndWallShearStress) {
  const auto [kernel, eta] = GetParam();
  // Channel along x: SOLID at x = 0 (at rest) and x = nx − 1 (moving with U ŷ); periodic in y, z.
  const int width = 16;  // fluid nodes x = 1 … 16; walls at x = 0.5 and 16.5
  const Grid grid(width + 2, 2, 2);
  const double rho0 = 1.0, U = 0.01;
  const RelaxationParameters r = relaxation_from_viscosities(rho0, eta, 1.0 / 9.0);
  auto lattice = make_lattice(kernel, grid, rho0, r);
  for (int z = 0; z < grid.nz(); ++z) {
    for (int y = 0; y < grid.ny(); ++y) {
      lattice->set_node_type(grid.index(0, y, z), NodeType::SOLID);
      lattice->set_node_type(grid.index(grid.nx() - 1, y, z), NodeType::SOLID);
    }
  }
  lattice->update_geometry();
  const double x_top = grid.nx() - 1.5;  // half-way wall position of the moving wall
  lattice->set_wall_velocities([&](const Eigen::Vector3d& midpoint) {
    return midpoint.x() > 0.5 * x_top ? Eigen::Vector3d(0.0, U, 0.0) : Eigen::Vector3d::Zero();
  });
  const double L = x_top - 0.5;  // effective width between the half-way walls
  // The slowest transient decays as exp(−ν π² t / L²): run 25 of its e-folding times.
  const int steps = static_cast<int>(25.0 * L * L / (M_PI * M_PI * eta / rho0));
  for (int s = 0; s < steps; ++s) lattice->step();
  double profile_error = 0.0;
  for (int x = 1; x <= width; ++x) {
    const double expected = U * (x - 0.5) / L;
    const Eigen::Vector3d v = lattice->velocity(grid.index(x, 1, 1));
    profile_error = std::max(profile_error, std::abs(v.y() - expected) / U);
    EXPECT_LT(std::abs(v.x()) + std::abs(v.z()), 1e-10 * U);
  }
  Eigen::Vector3d top = Eigen::Vector3d::Zero(), bottom = Eigen::Vector3d::Zero();
  for (const BoundaryLink& link : lattice->boundary_links()) {
    (link.midpoint.x() > 0.5 * x_top ? top : bottom) += link.force;
  }
  const double area = grid.ny() * grid.nz();
  const double stress = eta * U / L;
  const double top_error = std::abs(-top.y() / area - stress) / stress;
  const double bottom_error = std::abs(bottom.y() / area - stress) / stress;
  const double normal = std::abs(top.x()) / area;
  std::printf(
      "[couette %s eta=%.4f] max |u_y - U(x-1/2)/L|/U = %.2e; wall stress: moving %.9e, "
      "fixed %.9e, eta U/L = %.9e (rel. errors %.2e, %.2e); normal force per area / stress "
      "%.2e\n",
      test::kernel_label(kernel).c_str(), eta, profile_error, -top.y() / area, bottom.y() / area,
      stress, top_error, bottom_error, normal / stress);
  // Couette flow is an exact steady state of the linearised lattice (Eqs. 1, 5, 6, 12 with
  // half-way walls: the linear profile has no second derivative, so no discretisation error
  // enters), so what remains is (a) the slowest transient, exp(−25) = 1.4e-11 of U after the 25
  // e-folding times run here, (b) round-off, and (c) for λ ≠ −1 only, a nonlinear correction of
  // relative order U² (the lattice's O(Ma²) compressibility/cubic-velocity error; at λ = −1 the
  // stress is reset to equilibrium every step and it vanishes). Measured at U = 0.01:
  // profile 8.8e-12 (η = 1/6, both kernels), 2.62e-6 (η = 7/6), 4.22e-7 (η = 0.02); the last two
  // fall exactly 100-fold at U = 0.001 (2.62e-8, 4.22e-9), i.e. they are (c), ≤ 0.027 U².
  // Bound: 1e-10 (7× the transient) + 0.04 U². The wall stress shows no (c): measured ≤ 2.9e-11
  // for every η (the transient plus round-off); bound 3e-10. A 1 % error in λ(η) moves the
  // stress by ≥ 1 %.
  EXPECT_LT(profile_error, 1e-10 + 0.04 * U * U);
  EXPECT_LT(top_error, 3e-10);
  EXPECT_LT(bottom_error, 3e-10);
  // Normal forces: the pressure excess is zero at ρ_0 (Eq. 15), so only the transient and the
  // O(U²) density change remain: measured ≤ 6.8e-10 of the stress at λ = −1, 4.7e-8 at η = 0.02
  // (where the stress itself is small); bound 5e-7 (10×).
  EXPECT_LT(normal, 5e-7 * stress);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, CouetteTest,
    ::testing::Values(CouetteCase{Kernel::Reference, 1.0 / 6.0},
                      CouetteCase{Kernel::Fast, 1.0 / 6.0}, CouetteCase{Kernel::Fast, 7.0 / 6.0},
                      CouetteCase{Kernel::Fast, 0.02}),
    [](const auto& info) {
      return test::kernel_label(info.param.kernel) + "_eta" +
             std::to_string(static_cast<int>(info.param.shear_viscosity * 1000 + 0.5)) + "milli";
    });

}  // namespace
}  // namespace lbmlsm::fluid
