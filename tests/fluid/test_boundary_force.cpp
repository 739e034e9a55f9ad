// Eq. (15): the equilibrium-pressure subtraction of the link force, and the boundary-link list.
#include <gtest/gtest.h>

#include "fluid_test_support.hpp"

namespace lbmlsm::fluid {
namespace {

using test::Kernel;
using test::make_lattice;

class BoundaryForceTest : public ::testing::TestWithParam<Kernel> {};

// A closed channel: SOLID walls at x = 0 and x = nx − 1, periodic in y and z.
std::unique_ptr<FluidLattice> channel(Kernel kernel, const Grid& grid, double rho0) {
  auto lattice = make_lattice(kernel, grid, rho0, RelaxationParameters{-1.0, -1.0});
  for (int z = 0; z < grid.nz(); ++z) {
    for (int y = 0; y < grid.ny(); ++y) {
      lattice->set_node_type(grid.index(0, y, z), NodeType::SOLID);
      lattice->set_node_type(grid.index(grid.nx() - 1, y, z), NodeType::SOLID);
    }
  }
  lattice->update_geometry();
  return lattice;
}

TEST_P(BoundaryForceTest, LinkListHasHalfWayMidpoints) {
  const Grid grid(8, 4, 3, Eigen::Vector3d(-10.0, 2.0, 0.5));
  auto lattice = channel(GetParam(), grid, 1.0);
  const auto& links = lattice->boundary_links();
  // Five D3Q19 directions cross each wall per wall node: 2 walls × 4 × 3 × 5.
  ASSERT_EQ(links.size(), 2u * 4u * 3u * 5u);
  for (const BoundaryLink& link : links) {
    const auto i = static_cast<std::size_t>(link.direction);
    const Eigen::Vector3d e(D3Q19::e[i][0], D3Q19::e[i][1], D3Q19::e[i][2]);
    EXPECT_EQ(lattice->node_type(link.node), NodeType::FLUID);
    EXPECT_EQ(lattice->node_type(link.wall_node), NodeType::SOLID);
    EXPECT_EQ(link.wall_node, grid.neighbour(link.node, link.direction));
    EXPECT_LT((link.midpoint - (grid.position(link.node) + 0.5 * e)).norm(), 1e-15);
    EXPECT_TRUE(std::abs(link.midpoint.x() - (-9.5)) < 1e-15 ||
                std::abs(link.midpoint.x() - (-3.5)) < 1e-15);
  }
}

TEST_P(BoundaryForceTest, FluidAtRestAtReferenceDensityExertsNoForce) {
  const Grid grid(8, 4, 4);
  const double rho0 = 1.7;
  auto lattice = channel(GetParam(), grid, rho0);
  for (int s = 0; s < 4; ++s) {
    lattice->step();
    double largest = 0.0;
    for (const BoundaryLink& link : lattice->boundary_links()) {
      largest = std::max(largest, link.force.cwiseAbs().maxCoeff());
    }
    // F_b = 2ρ_0 a_i e_i exactly cancels the subtraction: zero to round-off.
    EXPECT_LT(largest, 1e-15) << "step " << s;
  }
}

TEST_P(BoundaryForceTest, DensityExcessGivesPressureTimesArea) {
  // Fluid at rest at ρ_0 (1 + δ): F̄_b = 2ρ_0 δ a_i e_i per link, and per unit wall area the
  // force is the excess pressure δ ρ_0 c_f², pointing into the wall.
  const Grid grid(8, 4, 4);
  const double rho0 = 1.7, delta = 0.01;
  auto lattice = channel(GetParam(), grid, rho0);
  for (Index n = 0; n < grid.size(); ++n) {
    if (lattice->node_type(n) == NodeType::FLUID) {
      lattice->set_equilibrium(n, rho0 * (1.0 + delta), Eigen::Vector3d::Zero());
    }
  }
  for (int s = 0; s < 3; ++s) {
    lattice->step();
    Eigen::Vector3d left = Eigen::Vector3d::Zero(), right = Eigen::Vector3d::Zero();
    for (const BoundaryLink& link : lattice->boundary_links()) {
      const auto i = static_cast<std::size_t>(link.direction);
      const Eigen::Vector3d e(D3Q19::e[i][0], D3Q19::e[i][1], D3Q19::e[i][2]);
      EXPECT_LT((link.force - 2.0 * rho0 * delta * D3Q19::a[i] * e).norm(), 1e-15);
      (grid.coordinates(link.wall_node)[0] == 0 ? left : right) += link.force;
    }
    const double area = grid.ny() * grid.nz();
    const double pressure_excess = delta * rho0 * D3Q19::cs2;
    EXPECT_NEAR(right.x() / area, pressure_excess, 1e-15);
    EXPECT_NEAR(left.x() / area, -pressure_excess, 1e-15);
    EXPECT_NEAR(right.y(), 0.0, 1e-15);
    EXPECT_NEAR(right.z(), 0.0, 1e-15);
  }
}

TEST_P(BoundaryForceTest, PrescribedWallVelocityCallback) {
  const Grid grid(8, 4, 4);
  auto lattice = channel(GetParam(), grid, 1.0);
  lattice->set_wall_velocities(
      [](const Eigen::Vector3d& r) { return Eigen::Vector3d(0.0, 0.01 * r.x(), 0.0); });
  for (const BoundaryLink& link : lattice->boundary_links()) {
    EXPECT_EQ(link.wall_velocity, Eigen::Vector3d(0.0, 0.01 * link.midpoint.x(), 0.0));
  }
  // A node-type change invalidates the list until update_geometry().
  lattice->set_node_type(grid.index(3, 0, 0), NodeType::SOLID);
  EXPECT_THROW(lattice->boundary_links(), Error);
  EXPECT_THROW(lattice->step(), Error);
  lattice->update_geometry();
  EXPECT_NO_THROW(lattice->step());
}

INSTANTIATE_TEST_SUITE_P(Kernels, BoundaryForceTest,
                         ::testing::Values(Kernel::Reference, Kernel::Fast),
                         [](const auto& info) { return test::kernel_label(info.param); });

}  // namespace
}  // namespace lbmlsm::fluid
