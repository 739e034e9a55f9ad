// The incremental update_geometry() of FluidLattice that ShellCoupling relies on (paper Sec. II C:
// the boundary links change only next to converted nodes): equal to a full rebuild, with link
// origins that name the same (node, direction).
#include <gtest/gtest.h>
#include <omp.h>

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

TEST(IncrementalGeometry, NonFluidChangesKeepTheLinks) {
  // SOLID <-> INACTIVE changes only (the vacuum side of a moving shell): the automatic update
  // keeps the list (links equal to a full rebuild, origins the identity, wall velocities and
  // forces reset) and the kernel's lists (bit-identical steps against the full rebuild).
  const Grid grid(14, 12, 10);
  FastFluidLattice inc(grid, 1.0, RelaxationParameters{-0.9, -1.1});
  FastFluidLattice full(grid, 1.0, RelaxationParameters{-0.9, -1.1});
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<Index> pick(0, grid.size() - 1);
  for (int k = 0; k < 300; ++k) {
    const Index n = pick(rng);
    const NodeType type = k % 2 == 0 ? NodeType::SOLID : NodeType::INACTIVE;
    inc.set_node_type(n, type);
    full.set_node_type(n, type);
  }
  inc.update_geometry();
  full.update_geometry(FluidLattice::GeometryUpdate::Full);
  test::randomise(inc, 3);
  test::randomise(full, 3);
  const auto wall = [](const Eigen::Vector3d& p) {
    return Eigen::Vector3d(0.01 * p.y(), -0.02, 0.003 * p.z());
  };
  for (int s = 0; s < 4; ++s) {
    inc.set_wall_velocities(wall);
    full.set_wall_velocities(wall);
    inc.step();  // links carry forces now
    full.step();
    Index changed = 0;
    for (int k = 0; k < 60; ++k) {
      const Index n = pick(rng);
      const NodeType type = inc.node_type(n);
      if (type == NodeType::FLUID) continue;
      const NodeType other = type == NodeType::SOLID ? NodeType::INACTIVE : NodeType::SOLID;
      inc.set_node_type(n, other);
      full.set_node_type(n, other);
      ++changed;
    }
    ASSERT_GT(changed, 0);
    EXPECT_FALSE(inc.geometry_up_to_date());
    const Index fluid = inc.fluid_node_count();
    inc.update_geometry();
    full.update_geometry(FluidLattice::GeometryUpdate::Full);
    EXPECT_TRUE(inc.last_geometry_update_incremental());
    EXPECT_EQ(inc.fluid_node_count(), fluid);
    const auto& a = inc.boundary_links();
    const auto& b = full.boundary_links();
    ASSERT_EQ(a.size(), b.size());
    for (std::size_t l = 0; l < a.size(); ++l) {
      ASSERT_EQ(a[l].node, b[l].node);
      ASSERT_EQ(a[l].direction, b[l].direction);
      ASSERT_EQ(a[l].wall_node, b[l].wall_node);
      ASSERT_EQ(a[l].midpoint, b[l].midpoint);
      ASSERT_EQ(inc.link_origins()[l], static_cast<Index>(l));
      ASSERT_EQ(full.link_origins()[l], static_cast<Index>(l));
      ASSERT_EQ(a[l].wall_velocity, Eigen::Vector3d::Zero());
      ASSERT_EQ(a[l].force, Eigen::Vector3d::Zero());
    }
    inc.set_wall_velocities(wall);
    full.set_wall_velocities(wall);
    inc.step();
    full.step();
    EXPECT_EQ(test::relative_difference(inc, full), 0.0) << "step " << s;
  }
  // A fluid change after them still updates the links around it (the flag was reset).
  Index node = 0;
  while (inc.node_type(node) != NodeType::FLUID) ++node;
  inc.convert_to_solid(node);
  full.convert_to_solid(node);
  inc.update_geometry();
  full.update_geometry(FluidLattice::GeometryUpdate::Full);
  ASSERT_EQ(inc.boundary_links().size(), full.boundary_links().size());
  for (std::size_t l = 0; l < inc.boundary_links().size(); ++l) {
    ASSERT_EQ(inc.boundary_links()[l].node, full.boundary_links()[l].node);
    ASSERT_EQ(inc.boundary_links()[l].direction, full.boundary_links()[l].direction);
    ASSERT_EQ(inc.link_origins()[l], full.link_origins()[l]);
  }
}


TEST(IncrementalGeometry, ParallelMergeEqualsFullRebuildOnAnyThreadCount) {
  // A box large enough for the threaded plan and copy of the incremental update (> 256 affected
  // nodes, > 16 384 links): on 1, 2 and 3 threads, the same links and origins as a full pass,
  // with the wall velocities and forces of every link reset to zero.
  const Grid grid(48, 40, 36);
  const int saved = omp_get_max_threads();
  for (const int threads : {1, 2, 3}) {
    omp_set_num_threads(threads);
    FastFluidLattice inc(grid, 1.0, RelaxationParameters{-1.0, -1.0});
    FastFluidLattice full(grid, 1.0, RelaxationParameters{-1.0, -1.0});
    std::mt19937_64 rng(11);
    std::uniform_int_distribution<Index> pick(0, grid.size() - 1);
    for (int k = 0; k < 6000; ++k) {
      const Index n = pick(rng);
      inc.set_node_type(n, NodeType::SOLID);
      full.set_node_type(n, NodeType::SOLID);
    }
    inc.update_geometry();
    full.update_geometry(FluidLattice::GeometryUpdate::Full);
    ASSERT_GT(inc.boundary_links().size(), 16384u);
    for (int s = 0; s < 5; ++s) {
      for (BoundaryLink& l : inc.boundary_links()) l.wall_velocity = Eigen::Vector3d(1.0, 2.0, 3.0);
      for (BoundaryLink& l : inc.boundary_links()) l.force = Eigen::Vector3d(-1.0, 0.5, 4.0);
      for (int k = 0; k < 100 + 200 * s; ++k) {
        const Index n = pick(rng);
        for (FluidLattice* l : {static_cast<FluidLattice*>(&inc), static_cast<FluidLattice*>(&full)}) {
          if (l->node_type(n) == NodeType::FLUID) {
            l->convert_to_solid(n);
          } else {
            l->convert_to_fluid(n, 1.0, Eigen::Vector3d::Zero());
          }
        }
      }
      inc.update_geometry();
      full.update_geometry(FluidLattice::GeometryUpdate::Full);
      ASSERT_TRUE(inc.last_geometry_update_incremental()) << threads << " threads, step " << s;
      const auto& a = inc.boundary_links();
      const auto& b = full.boundary_links();
      ASSERT_EQ(a.size(), b.size()) << threads << " threads, step " << s;
      for (std::size_t l = 0; l < a.size(); ++l) {
        ASSERT_EQ(a[l].node, b[l].node);
        ASSERT_EQ(a[l].direction, b[l].direction);
        ASSERT_EQ(a[l].wall_node, b[l].wall_node);
        ASSERT_EQ(a[l].midpoint, b[l].midpoint);
        ASSERT_EQ(a[l].wall_velocity, Eigen::Vector3d::Zero());
        ASSERT_EQ(a[l].force, Eigen::Vector3d::Zero());
        ASSERT_EQ(inc.link_origins()[l], full.link_origins()[l]) << threads << " threads, link " << l;
      }
    }
  }
  omp_set_num_threads(saved);
}

}  // namespace
}  // namespace lbmlsm::fluid
