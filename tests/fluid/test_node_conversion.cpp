// Node creation and destruction (Sec. II C): the new node's moments, mass/momentum accounting,
// and the fast kernel's AA layouts under conversion.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>

#include "fluid_test_support.hpp"
#include "lbmlsm/fluid/collision.hpp"

namespace lbmlsm::fluid {
namespace {

using test::Kernel;
using test::make_lattice;

class NodeConversionTest : public ::testing::TestWithParam<std::tuple<Kernel, int>> {};

TEST_P(NodeConversionTest, CreatedNodeHasStatedMomentsAndAccountsMass) {
  const auto [kernel, steps_before] = GetParam();  // odd steps: the fast kernel's swapped layout
  const Grid grid(8, 6, 5);
  auto lattice = make_lattice(kernel, grid, 1.0, RelaxationParameters{-0.8, -1.2});
  const Index hole = grid.index(4, 3, 2);
  lattice->set_node_type(hole, NodeType::SOLID);
  lattice->update_geometry();
  test::randomise(*lattice, 9);
  for (int s = 0; s < steps_before; ++s) lattice->step();

  const double m0 = lattice->total_mass();
  const Eigen::Vector3d p0 = lattice->total_momentum();
  const double rho = lattice->mean_neighbour_density(hole);
  // All 18 neighbours of the hole are fluid: the mean of their Σ_i f_i, summed here from the
  // distributions (random, ρ = 1 ± 5 %, each f_i ± 10 %). Same summation order as the lattice
  // up to the order of the f_i: round-off only, measured ≤ 5.6e-16 (2.5 ulp); bound 2e-15. A
  // 1 % error would be 1e-2, and ρ_0 = 1 misses by 6.8e-4 and 3.1e-3 here.
  double sum = 0.0;
  for (int i = 1; i < D3Q19::Q; ++i) {
    std::array<double, D3Q19::Q> g{};
    lattice->get_distributions(grid.neighbour(hole, i), g.data());
    for (double x : g) sum += x;
  }
  std::printf("[ conversion ] mean neighbour density %.17f, |mean - sum/18| = %.2e\n", rho,
              std::abs(rho - sum / 18.0));
  EXPECT_NEAR(rho, sum / 18.0, 2e-15);
  EXPECT_GT(std::abs(rho - 1.0), 1e-4);  // the random state is not at ρ_0
  const Eigen::Vector3d v(0.02, -0.03, 0.01);
  const MassMomentum created = lattice->convert_to_fluid(hole, rho, v);
  EXPECT_EQ(lattice->node_type(hole), NodeType::FLUID);
  EXPECT_FALSE(lattice->geometry_up_to_date());
  EXPECT_THROW(lattice->convert_to_fluid(hole, rho, v), Error);
  // Moments of the new node (Eqs. 2–4): ρ, ρv, ρ c_f² I + ρvv.
  std::array<double, D3Q19::Q> f{};
  lattice->get_distributions(hole, f.data());
  const Moments m = moments(f.data());
  EXPECT_NEAR(m.density, rho, 1e-15);
  EXPECT_LT((lattice->velocity(hole) - v).norm(), 1e-15);
  EXPECT_LT(
      (m.momentum_flux - (rho * D3Q19::cs2 * Eigen::Matrix3d::Identity() + rho * v * v.transpose()))
          .cwiseAbs()
          .maxCoeff(),
      1e-15);
  EXPECT_NEAR(created.mass, rho, 1e-15);
  EXPECT_LT((created.momentum - rho * v).norm(), 1e-15);
  EXPECT_NEAR(lattice->total_mass(), m0 + created.mass, 1e-12);
  EXPECT_LT((lattice->total_momentum() - (p0 + created.momentum)).norm(), 1e-12);

  // Destruction returns exactly what the node held.
  const Index gone = grid.index(1, 1, 1);
  const double rho_gone = lattice->density(gone);
  const Eigen::Vector3d j_gone = lattice->momentum(gone);
  const double m1 = lattice->total_mass();
  const Eigen::Vector3d p1 = lattice->total_momentum();
  const MassMomentum removed = lattice->convert_to_solid(gone);
  EXPECT_EQ(lattice->node_type(gone), NodeType::SOLID);
  EXPECT_EQ(removed.mass, rho_gone);
  EXPECT_EQ(removed.momentum, j_gone);
  EXPECT_NEAR(lattice->total_mass(), m1 - removed.mass, 1e-12);
  EXPECT_LT((lattice->total_momentum() - (p1 - removed.momentum)).norm(), 1e-12);
  EXPECT_THROW(lattice->convert_to_solid(gone), Error);
  lattice->update_geometry();
  EXPECT_NO_THROW(lattice->step());
}

TEST(NodeConversion, MeanNeighbourDensityCountsFluidNeighboursOnlyAndFallsBackToRho0) {
  // A 3×3×3 solid block in a random fluid: its centre has no fluid neighbour, so the mean is
  // the reference density ρ_0 (exactly); a face centre of the block has 5 fluid neighbours
  // among its 18 (e_i with a component along the outward normal), an edge centre 9: the mean
  // must be over those only.
  const Grid grid(9, 9, 9);
  const double rho0 = 1.3;
  auto lattice = make_lattice(Kernel::Fast, grid, rho0, RelaxationParameters{-0.8, -1.2});
  for (int z = 3; z <= 5; ++z)
    for (int y = 3; y <= 5; ++y)
      for (int x = 3; x <= 5; ++x) lattice->set_node_type(grid.index(x, y, z), NodeType::SOLID);
  lattice->update_geometry();
  test::randomise(*lattice, 13);
  EXPECT_EQ(lattice->mean_neighbour_density(grid.index(4, 4, 4)), rho0);
  for (const Index node : {grid.index(3, 4, 4), grid.index(3, 3, 4)}) {
    double sum = 0.0;
    int count = 0;
    for (int i = 1; i < D3Q19::Q; ++i) {
      const Index nb = grid.neighbour(node, i);
      const auto c = grid.coordinates(nb);
      const bool inside = c[0] >= 3 && c[0] <= 5 && c[1] >= 3 && c[1] <= 5 && c[2] >= 3 && c[2] <= 5;
      if (inside) continue;
      std::array<double, D3Q19::Q> g{};
      lattice->get_distributions(nb, g.data());
      for (double x : g) sum += x;
      ++count;
    }
    EXPECT_EQ(count, node == grid.index(3, 4, 4) ? 5 : 9);
    EXPECT_NEAR(lattice->mean_neighbour_density(node), sum / count, 2e-15);  // round-off, as above
  }
}

INSTANTIATE_TEST_SUITE_P(Kernels, NodeConversionTest,
                         ::testing::Combine(::testing::Values(Kernel::Reference, Kernel::Fast),
                                            ::testing::Values(2, 3)),
                         [](const auto& info) {
                           return test::kernel_label(std::get<0>(info.param)) + "_after" +
                                  std::to_string(std::get<1>(info.param)) + "steps";
                         });

TEST(NodeConversion, FastKernelMatchesReferenceThroughConversionsInBothLayouts) {
  // Conversions after even and odd step counts (natural and swapped AA layouts), with moving
  // walls, then further steps: the fast kernel must still follow the reference.
  const Grid grid(10, 8, 6);
  const RelaxationParameters r{-0.9, -1.1};
  ReferenceFluidLattice ref(grid, 1.0, r);
  FastFluidLattice fast(grid, 1.0, r);
  std::vector<Index> solid;
  for (int z = 0; z < grid.nz(); ++z) {
    for (int y = 0; y < grid.ny(); ++y) {
      solid.push_back(grid.index(0, y, z));
      solid.push_back(grid.index(5, y, z));
    }
  }
  for (FluidLattice* l : {static_cast<FluidLattice*>(&ref), static_cast<FluidLattice*>(&fast)}) {
    for (Index n : solid) l->set_node_type(n, NodeType::SOLID);
    l->update_geometry();
    test::randomise(*l, 31);
  }
  const auto wall = [](const Eigen::Vector3d& p) {
    return Eigen::Vector3d(0.01 * p.y(), -0.02, 0.003 * p.z());
  };
  for (int s = 0; s < 9; ++s) {
    // Move the wall plane x = 5 to x = 6 before steps 0 and 6 and back before step 3: the
    // conversions happen in the natural, swapped and natural layouts.
    if (s == 3) {
      EXPECT_TRUE(fast.swapped_layout());
    }
    for (FluidLattice* l : {static_cast<FluidLattice*>(&ref), static_cast<FluidLattice*>(&fast)}) {
      for (int z = 0; z < grid.nz(); ++z) {
        for (int y = 0; y < grid.ny(); ++y) {
          const Index a = grid.index(5, y, z), b = grid.index(6, y, z);
          const bool forward = (s / 3) % 2 == 0;
          const Index to_solid = forward ? b : a, to_fluid = forward ? a : b;
          if (l->node_type(to_fluid) != NodeType::FLUID) {
            l->convert_to_solid(to_solid);
            l->convert_to_fluid(to_fluid, l->mean_neighbour_density(to_fluid),
                                wall(grid.position(to_fluid)));
          }
        }
      }
      l->update_geometry();
      l->set_wall_velocities(wall);
      l->step();
    }
    EXPECT_LT(test::relative_difference(fast, ref), 1e-13) << "step " << s;
  }
}

}  // namespace
}  // namespace lbmlsm::fluid
