// FluidLattice::fluid_moments(): the fast kernel's pass over its fluid segments equals the plain
// reference pass (get_distributions() node by node) bit for bit in both AA layouts, for any
// thread count, on a periodic box whose fluid crosses every face; its sums agree with
// total_mass() / total_momentum() (another summation order) to a round-off bound, and its
// extremes find planted nodes.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "fluid_test_support.hpp"

namespace lbmlsm::fluid {
namespace {

/// Every field, compared exactly (the same operations in the same order: no tolerance).
void expect_identical(const FluidMoments& a, const FluidMoments& b, const std::string& what) {
  EXPECT_EQ(a.fluid_nodes, b.fluid_nodes) << what;
  EXPECT_EQ(a.mass, b.mass) << what;
  EXPECT_EQ(a.momentum.x(), b.momentum.x()) << what;
  EXPECT_EQ(a.momentum.y(), b.momentum.y()) << what;
  EXPECT_EQ(a.momentum.z(), b.momentum.z()) << what;
  EXPECT_EQ(a.kinetic_energy, b.kinetic_energy) << what;
  EXPECT_EQ(a.abs_mass, b.abs_mass) << what;
  EXPECT_EQ(a.min_density, b.min_density) << what;
  EXPECT_EQ(a.min_density_node, b.min_density_node) << what;
  EXPECT_EQ(a.max_u2, b.max_u2) << what;
  EXPECT_EQ(a.max_u2_node, b.max_u2_node) << what;
  EXPECT_EQ(a.non_finite_node, b.non_finite_node) << what;
}

/// 41 × 37 × 35 = 53 095 nodes (13 summation blocks of 4096, whose boundaries fall inside
/// x-rows), about 80 % fluid: more than FastFluidLattice::parallel_threshold, so the pass runs
/// on the OpenMP threads. SOLID islands split the rows into several segments, and fluid lies
/// on all six periodic faces (the segments at x = 0 and nx − 1, and rows at y, z = 0, n − 1,
/// have wrapped neighbour offsets in the swapped layout).
struct Box {
  Grid grid{41, 37, 35};
  FastFluidLattice lattice{grid, 1.0, RelaxationParameters{-1.3, -0.8}};
  Box() {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (Index n = 0; n < grid.size(); ++n)
      if (u(rng) < 0.2) lattice.set_node_type(n, u(rng) < 0.5 ? NodeType::SOLID : NodeType::INACTIVE);
    lattice.update_geometry();
    std::uniform_real_distribution<double> w(-0.02, 0.02);
    for (BoundaryLink& link : lattice.boundary_links())
      link.wall_velocity = Eigen::Vector3d(w(rng), w(rng), w(rng));
    test::randomise(lattice, 3);
  }
};

TEST(FluidMoments, FastPassEqualsTheReferenceInBothLayoutsForAnyThreadCount) {
  Box box;
  ASSERT_GT(box.lattice.fluid_node_count(), FastFluidLattice::parallel_threshold);
  const int threads_before = omp_get_max_threads();
  for (int step = 0; step < 3; ++step) {  // natural, swapped, natural layout
    ASSERT_EQ(box.lattice.swapped_layout(), step % 2 == 1);
    const FluidMoments reference = box.lattice.reference_fluid_moments();
    for (int threads = 1; threads <= 3; ++threads) {
      omp_set_num_threads(threads);
      expect_identical(box.lattice.fluid_moments(), reference,
                       "step " + std::to_string(step) + ", " + std::to_string(threads) + " threads");
    }
    omp_set_num_threads(threads_before);
    // Against sums in another order (FluidLattice::total_mass(), total_momentum(): one serial
    // sum over the box of density(), momentum()). With every f_i > 0 (random_distribution), a
    // node's ρ or j_a (≤ 19 terms) is within 19 ε ρ of exact, and a serial sum of n nodes adds
    // n ε Σρ: each side is within (n + 19) ε Σρ of the exact sum per component, so they differ
    // by at most twice that (√3 times for |Δj|).
    const double eps = std::numeric_limits<double>::epsilon();
    const double bound =
        2.0 * eps * reference.abs_mass * static_cast<double>(reference.fluid_nodes + 19);
    EXPECT_EQ(reference.fluid_nodes, box.lattice.fluid_node_count());
    EXPECT_NEAR(reference.mass, box.lattice.total_mass(), bound);
    EXPECT_LT((reference.momentum - box.lattice.total_momentum()).norm(), std::sqrt(3.0) * bound);
    EXPECT_GT(reference.momentum.norm(), 1.0);  // random states carry momentum: compared for real
    box.lattice.step();
  }
}

/// The 19 distributions of every FLUID node and every link force, compared exactly.
void expect_same_state(const FastFluidLattice& a, const FastFluidLattice& b, const std::string& what) {
  ASSERT_EQ(a.swapped_layout(), b.swapped_layout()) << what;
  std::size_t differences = 0;
  double fa[19], fb[19];
  for (Index n = 0; n < a.grid().size(); ++n) {
    if (a.node_type(n) != NodeType::FLUID) continue;
    a.get_distributions(n, fa);
    b.get_distributions(n, fb);
    for (int i = 0; i < 19; ++i) differences += std::memcmp(&fa[i], &fb[i], sizeof(double)) != 0;
  }
  for (std::size_t l = 0; l < a.boundary_links().size(); ++l)
    differences += std::memcmp(a.boundary_links()[l].force.data(), b.boundary_links()[l].force.data(),
                               3 * sizeof(double)) != 0;
  EXPECT_EQ(differences, 0u) << what;
}

/// A sphere of fluid in a SOLID box (the paper's geometry, small; 41 k fluid nodes, above
/// FastFluidLattice::parallel_threshold): no fluid near the faces, so the fused moments sum
/// most blocks inside the sweeps.
struct Sphere {
  Grid grid{48, 48, 48};
  FastFluidLattice lattice{grid, 1.0, RelaxationParameters{-1.0, -1.0}};
  Sphere() {
    for (Index n = 0; n < grid.size(); ++n) {
      const auto c = grid.coordinates(n);
      const double dx = c[0] - 23.5, dy = c[1] - 24.0, dz = c[2] - 23.0;
      if (dx * dx + dy * dy + dz * dz >= 21.5 * 21.5) lattice.set_node_type(n, NodeType::SOLID);
    }
    lattice.update_geometry();
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> w(-0.02, 0.02);
    for (BoundaryLink& link : lattice.boundary_links())
      link.wall_velocity = Eigen::Vector3d(w(rng), w(rng), w(rng));
    test::randomise(lattice, 5);
  }
};

/// step_with_moments() against step() then fluid_moments() on an identical lattice: the same
/// state and the same moments, bit for bit, for 1–3 threads (different seams between the
/// threads' rows), both step parities, a planted NaN (non_finite_node) and both geometries.
template <class Lattice>
void check_fused(const std::string& name, bool expect_sweep_blocks) {
  const int threads_before = omp_get_max_threads();
  for (int threads = 1; threads <= 3; ++threads) {
    omp_set_num_threads(threads);
    Lattice fused, separate;
    for (int step = 0; step < 5; ++step) {
      if (step == 3) {  // a NaN: the moments of the next state name the first non-finite node
        for (FastFluidLattice* l : {&fused.lattice, &separate.lattice}) {
          Index node = 0;  // the middle fluid node
          for (Index k = 0; k <= l->fluid_node_count() / 2; ++node)
            k += l->node_type(node) == NodeType::FLUID;
          --node;
          double f[19];
          l->get_distributions(node, f);
          f[7] = NAN;
          l->set_distributions(node, f);
        }
      }
      const std::string what = name + ", " + std::to_string(threads) + " threads, step " + std::to_string(step);
      const FluidMoments m = fused.lattice.step_with_moments();
      separate.lattice.step();
      expect_same_state(fused.lattice, separate.lattice, what);
      expect_identical(m, separate.lattice.fluid_moments(), what);
      expect_identical(m, separate.lattice.reference_fluid_moments(), what + " (reference)");
      EXPECT_EQ(fused.lattice.time(), separate.lattice.time()) << what;
      if (step == 3) {
        EXPECT_GE(m.non_finite_node, 0) << what;
      }
      if (expect_sweep_blocks) {  // 1–3 threads
        EXPECT_GT(fused.lattice.moments_blocks_in_sweep(), 0) << what;
      }
    }
  }
  omp_set_num_threads(threads_before);
}

/// Below FastFluidLattice::parallel_threshold: the step and the moments on one thread.
struct SmallBox {
  Grid grid{17, 13, 11};
  FastFluidLattice lattice{grid, 1.0, RelaxationParameters{-1.2, -0.9}};
  SmallBox() {
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (Index n = 0; n < grid.size(); ++n)
      if (u(rng) < 0.15) lattice.set_node_type(n, NodeType::SOLID);
    lattice.update_geometry();
    test::randomise(lattice, 9);
  }
};

TEST(FluidMoments, StepWithMomentsEqualsStepThenThePass) {
  {
    Sphere s;
    ASSERT_GT(s.lattice.fluid_node_count(), FastFluidLattice::parallel_threshold);
  }
  check_fused<Box>("periodic box", true);
  check_fused<Sphere>("sphere", true);
  check_fused<SmallBox>("small box", false);
}

TEST(FluidMoments, ExtremesAndNonFiniteNodesAreFoundInTheSwappedLayout) {
  Box box;
  box.lattice.step();  // swapped layout: f_i(r) sits at the neighbours
  ASSERT_TRUE(box.lattice.swapped_layout());
  // Random states: ρ ∈ ρ_0 (1 ± 0.05) (1 ± 0.1), |u| ≲ 0.1 (test::random_distribution). Plant a
  // density below and a speed above every other node's, at nodes on periodic faces.
  const Grid& g = box.grid;
  Index low = -1, fast = -1, bad = -1;
  for (Index n = 0; n < g.size(); ++n) {
    if (box.lattice.node_type(n) != NodeType::FLUID) continue;
    const auto c = g.coordinates(n);
    if (low < 0 && c[0] == g.nx() - 1) low = n;
    else if (fast < 0 && c[0] == 0 && c[1] > 3) fast = n;
    else if (bad < 0 && c[2] == g.nz() - 1 && c[0] == 0) bad = n;
  }
  ASSERT_GE(std::min({low, fast, bad}), 0);
  double f[19];
  equilibrium(0.25, Eigen::Vector3d(0.0, 0.01, 0.0), f);
  box.lattice.set_distributions(low, f);
  equilibrium(1.0, Eigen::Vector3d(0.0, 0.0, -0.3), f);
  box.lattice.set_distributions(fast, f);
  box.lattice.get_distributions(bad, f);
  f[13] = -INFINITY;
  box.lattice.set_distributions(bad, f);

  const FluidMoments m = box.lattice.fluid_moments();
  expect_identical(m, box.lattice.reference_fluid_moments(), "planted");
  EXPECT_EQ(m.min_density_node, low);
  EXPECT_NEAR(m.min_density, 0.25, 1e-14);  // Σ f_eq = ρ to round-off: 19 ε ρ ≈ 1e-15
  EXPECT_EQ(m.max_u2_node, fast);
  EXPECT_NEAR(m.max_u2, 0.09, 1e-14);
  EXPECT_EQ(m.non_finite_node, bad);
  EXPECT_EQ(m.fluid_nodes, box.lattice.fluid_node_count() - 1);  // the bad node is not summed
  EXPECT_TRUE(std::isfinite(m.mass));
}

}  // namespace
}  // namespace lbmlsm::fluid
