// The incremental update_geometry() of FluidLattice that ShellCoupling relies on (paper Sec. II C:
// the boundary links change only next to converted nodes): equal to a full rebuild, with link
// origins that name the same (node, direction).
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "fluid_test_support.hpp"

namespace lbmlsm::fluid {
namespace {

TEST(IncrementalGeometry, EqualsFullRebuildAndCarriesLinkOrigins) {
  // Random conversions on two fast lattices, one updated incrementally, one with full passes:
  // identical link lists, origins that name the same (node, direction), bit-identical steps.
  const Grid grid(14, 12, 10);
  FastFluidLattice inc(grid, 1.0, RelaxationParameters{-0.9, -1.1});
  FastFluidLattice full(grid, 1.0, RelaxationParameters{-0.9, -1.1});
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<Index> pick(0, grid.size() - 1);
  for (int k = 0; k < 200; ++k) {
    const Index n = pick(rng);
    inc.set_node_type(n, NodeType::SOLID);
    full.set_node_type(n, NodeType::SOLID);
  }
  inc.update_geometry();
  full.update_geometry(FluidLattice::GeometryUpdate::Full);
  test::randomise(inc, 3);
  test::randomise(full, 3);
  for (int s = 0; s < 6; ++s) {
    std::vector<BoundaryLink> before = inc.boundary_links();
    for (int k = 0; k < 30; ++k) {
      const Index n = pick(rng);
      for (FluidLattice* l : {static_cast<FluidLattice*>(&inc), static_cast<FluidLattice*>(&full)}) {
        if (l->node_type(n) == NodeType::FLUID) {
          l->convert_to_solid(n);
        } else {
          l->convert_to_fluid(n, 1.0 + 0.01 * k, Eigen::Vector3d(0.01, -0.02, 0.005 * s));
        }
      }
    }
    inc.update_geometry();
    full.update_geometry(FluidLattice::GeometryUpdate::Full);
    EXPECT_TRUE(inc.last_geometry_update_incremental());
    const auto& a = inc.boundary_links();
    const auto& b = full.boundary_links();
    ASSERT_EQ(a.size(), b.size());
    Index reused = 0;
    for (std::size_t l = 0; l < a.size(); ++l) {
      ASSERT_EQ(a[l].node, b[l].node);
      ASSERT_EQ(a[l].direction, b[l].direction);
      ASSERT_EQ(a[l].wall_node, b[l].wall_node);
      ASSERT_EQ(a[l].midpoint, b[l].midpoint);
      ASSERT_EQ(inc.link_origins()[l], full.link_origins()[l]);
      const Index o = inc.link_origins()[l];
      if (o >= 0) {
        ++reused;
        EXPECT_EQ(before[static_cast<std::size_t>(o)].node, a[l].node);
        EXPECT_EQ(before[static_cast<std::size_t>(o)].direction, a[l].direction);
      } else {
        for (const BoundaryLink& old : before)
          EXPECT_FALSE(old.node == a[l].node && old.direction == a[l].direction);
      }
    }
    EXPECT_GT(reused, 0);
    const auto wall = [](const Eigen::Vector3d& p) {
      return Eigen::Vector3d(0.01 * p.y(), -0.02, 0.003 * p.z());
    };
    inc.set_wall_velocities(wall);
    full.set_wall_velocities(wall);
    inc.step();
    full.step();
    EXPECT_EQ(test::relative_difference(inc, full), 0.0) << "step " << s;
  }
}

}  // namespace
}  // namespace lbmlsm::fluid
