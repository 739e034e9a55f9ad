// Whole-lattice properties of both kernels: conservation by periodic streaming and collision,
// the momentum balance of the link forces (Eq. 14), and agreement of the fast kernel with the
// reference kernel to round-off on random states with walls, moving walls and vacuum.
#include <gtest/gtest.h>
#include <omp.h>

#include <array>
#include <random>

#include "fluid_test_support.hpp"

namespace lbmlsm::fluid {
namespace {

using test::Kernel;
using test::make_lattice;

class KernelTest : public ::testing::TestWithParam<Kernel> {};

TEST_P(KernelTest, PeriodicStepsConserveMassAndMomentum) {
  // Eq. (1) on a periodic box without walls: Σρ and Σj are invariants (to round-off).
  const Grid grid(9, 6, 5);
  auto lattice = make_lattice(GetParam(), grid, 1.0, RelaxationParameters{-0.7, -0.3});
  test::randomise(*lattice, 11);
  const double m0 = lattice->total_mass();
  const Eigen::Vector3d p0 = lattice->total_momentum();
  ASSERT_GT(p0.norm(), 1e-2);  // a random state carries momentum
  for (int s = 0; s < 9; ++s) {
    lattice->step();
    EXPECT_NEAR(lattice->total_mass(), m0, 1e-13 * m0);
    EXPECT_LT((lattice->total_momentum() - p0).norm(), 1e-13 * m0);
  }
}

// Builds a lattice with a wall slab (x = 0), random SOLID islands and an INACTIVE block
// (behind the slab, touching fluid on purpose to exercise the vacuum rule).
void build_obstacles(FluidLattice& lattice, std::uint64_t seed) {
  const Grid& g = lattice.grid();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int z = 0; z < g.nz(); ++z) {
    for (int y = 0; y < g.ny(); ++y) {
      for (int x = 0; x < g.nx(); ++x) {
        const Index n = g.index(x, y, z);
        if (x == 0) {
          lattice.set_node_type(n, NodeType::SOLID);
        } else if (x >= g.nx() - 2 && y < g.ny() / 2) {
          lattice.set_node_type(n, NodeType::INACTIVE);
        } else if (u(rng) < 0.15) {
          lattice.set_node_type(n, NodeType::SOLID);
        }
      }
    }
  }
  lattice.update_geometry();
}

void random_wall_velocities(FluidLattice& lattice, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  for (BoundaryLink& link : lattice.boundary_links()) {
    link.wall_velocity = Eigen::Vector3d(u(rng), u(rng), u(rng));
  }
}

TEST_P(KernelTest, LinkForcesBalanceTheFluidMomentumChange) {
  // Eq. (14) is the momentum the fluid loses at the link: Σj(t+1) − Σj(t) = −Σ_b F_b, where
  // F_b = F̄_b + 2ρ_0 a_i e_i (Eq. 15). Mass changes by −Σ 2ρ_0 a_i e_i·v_b/c_f² (Eq. 12).
  const Grid grid(10, 7, 6);
  const double rho0 = 1.1;
  auto lattice = make_lattice(GetParam(), grid, rho0, RelaxationParameters{-1.3, -0.6});
  build_obstacles(*lattice, 3);
  test::randomise(*lattice, 5);
  ASSERT_GT(lattice->boundary_links().size(), 100u);
  for (int s = 0; s < 6; ++s) {
    random_wall_velocities(*lattice, 100 + static_cast<std::uint64_t>(s));
    const double m0 = lattice->total_mass();
    const Eigen::Vector3d p0 = lattice->total_momentum();
    lattice->step();
    Eigen::Vector3d exchanged = Eigen::Vector3d::Zero();
    double mass_in = 0.0;
    for (const BoundaryLink& link : lattice->boundary_links()) {
      const auto i = static_cast<std::size_t>(link.direction);
      const Eigen::Vector3d e(D3Q19::e[i][0], D3Q19::e[i][1], D3Q19::e[i][2]);
      exchanged += link.force + 2.0 * rho0 * D3Q19::a[i] * e;
      mass_in -= 2.0 * rho0 * D3Q19::a[i] * e.dot(link.wall_velocity) / D3Q19::cs2;
    }
    const Eigen::Vector3d dp = lattice->total_momentum() - p0;
    ASSERT_GT(exchanged.norm(), 1e-3);
    EXPECT_LT((dp + exchanged).norm(), 1e-12) << "step " << s;
    EXPECT_NEAR(lattice->total_mass() - m0, mass_in, 1e-12) << "step " << s;
  }
}

INSTANTIATE_TEST_SUITE_P(Kernels, KernelTest, ::testing::Values(Kernel::Reference, Kernel::Fast),
                         [](const auto& info) { return test::kernel_label(info.param); });

/// Sets the OpenMP thread count for its lifetime and restores the previous one.
class ScopedThreads {
 public:
  explicit ScopedThreads(int threads) : saved_(omp_get_max_threads()) {
    omp_set_num_threads(threads);
  }
  ~ScopedThreads() { omp_set_num_threads(saved_); }
  ScopedThreads(const ScopedThreads&) = delete;
  ScopedThreads& operator=(const ScopedThreads&) = delete;

 private:
  int saved_;
};

// The fast kernel against the reference kernel, step by step (both AA layouts), with fixed and
// moving walls, vacuum, λ ≠ −1. With `threads` = 2 (and above parallel_threshold fluid nodes,
// asserted) the fast kernel runs its OpenMP path on 2 threads, and a second fast lattice runs
// the same steps on 1 thread: the two must agree bit for bit (each node's collision and each
// link's bounce-back are computed by one thread, with no reductions), and both follow the
// reference to round-off.
void expect_kernels_agree(const Grid& grid, int steps, int threads) {
  const RelaxationParameters r{-1.6, -0.2};
  ReferenceFluidLattice ref(grid, 1.0, r);
  FastFluidLattice fast(grid, 1.0, r);
  FastFluidLattice serial(grid, 1.0, r);
  for (FluidLattice* l : {static_cast<FluidLattice*>(&ref), static_cast<FluidLattice*>(&fast),
                          static_cast<FluidLattice*>(&serial)}) {
    build_obstacles(*l, 21);
    test::randomise(*l, 22);
  }
  ASSERT_EQ(ref.boundary_links().size(), fast.boundary_links().size());
  ASSERT_EQ(fast.fluid_node_count() > FastFluidLattice::parallel_threshold, threads > 1);
  ASSERT_EQ(test::relative_difference(fast, ref), 0.0);
  for (int s = 0; s < steps; ++s) {
    random_wall_velocities(ref, 40 + static_cast<std::uint64_t>(s));
    random_wall_velocities(fast, 40 + static_cast<std::uint64_t>(s));
    random_wall_velocities(serial, 40 + static_cast<std::uint64_t>(s));
    ref.step();
    {
      const ScopedThreads scoped(threads);
      ASSERT_EQ(omp_get_max_threads(), threads);
      int team = 0;
#pragma omp parallel
      {
#pragma omp single
        team = omp_get_num_threads();
      }
      ASSERT_EQ(team, threads) << "the OpenMP runtime did not grant the threads";
      fast.step();
    }
    {
      const ScopedThreads scoped(1);
      serial.step();
    }
    EXPECT_EQ(fast.swapped_layout(), s % 2 == 0);
    const double diff = test::relative_difference(fast, ref);
    EXPECT_LT(diff, 1e-13) << "step " << s;
    EXPECT_GT(diff, 0.0) << "identical to the last bit: the test may not compare two kernels";
    EXPECT_EQ(test::relative_difference(fast, serial), 0.0)
        << "step " << s << ": " << threads << " threads and 1 thread differ";
    double force_diff = 0.0, force_scale = 0.0;
    for (std::size_t l = 0; l < ref.boundary_links().size(); ++l) {
      force_diff = std::max(
          force_diff,
          (fast.boundary_links()[l].force - ref.boundary_links()[l].force).cwiseAbs().maxCoeff());
      force_scale = std::max(force_scale, ref.boundary_links()[l].force.cwiseAbs().maxCoeff());
      ASSERT_EQ(fast.boundary_links()[l].force, serial.boundary_links()[l].force) << "step " << s;
    }
    EXPECT_LT(force_diff, 1e-13 * force_scale) << "step " << s;
  }
}

TEST(FastKernel, AgreesWithReferenceOnSmallLattice) {
  expect_kernels_agree(Grid(12, 10, 8), 7, 1);
}

TEST(FastKernel, AgreesWithReferenceOnThreadedLattice) {
  expect_kernels_agree(Grid(48, 32, 30), 3, 2);
}

TEST(FastKernel, AgreesWithReferenceOnSphereThroughGeometryChanges) {
  // The coupled run's geometry at small scale: a fluid sphere (R = 21, above the OpenMP
  // threshold, so 2 threads split its x-runs) in a solid box, with rotating and randomised walls,
  // and a cap of the surface layer destroyed after an even step and re-created after an odd one
  // (incremental geometry updates in both AA layouts). The fast kernel bounces each run's links
  // back right after its collision: it must follow the reference to round-off and agree bit for
  // bit with itself on 1 thread.
  const Grid grid(46, 46, 46);
  const RelaxationParameters r{-1.6, -0.2};
  ReferenceFluidLattice ref(grid, 1.0, r);
  FastFluidLattice fast(grid, 1.0, r);
  FastFluidLattice serial(grid, 1.0, r);
  const std::array<FluidLattice*, 3> all{&ref, &fast, &serial};
  const auto radius2 = [&](Index n) { return (grid.position(n) - Eigen::Vector3d(23, 23, 23)).squaredNorm(); };
  for (FluidLattice* l : all) {
    for (Index n = 0; n < grid.size(); ++n)
      if (radius2(n) >= 21.0 * 21.0) l->set_node_type(n, NodeType::SOLID);
    l->update_geometry();
    test::randomise(*l, 23);
  }
  ASSERT_GT(fast.fluid_node_count(), FastFluidLattice::parallel_threshold);
  for (int s = 0; s < 6; ++s) {
    for (FluidLattice* l : all) {
      if (s == 2 || s == 5) {  // after an even (s = 2) / odd (s = 5) number of steps
        for (Index n = 0; n < grid.size(); ++n) {
          const double r2 = radius2(n);
          // A cap of the outer shell: few enough nodes (≈ 1000) for an incremental update.
          if (r2 < 19.5 * 19.5 || r2 >= 21.0 * 21.0 || grid.coordinates(n)[0] < 38) continue;
          if (s == 2 && l->node_type(n) == NodeType::FLUID) l->convert_to_solid(n);
          if (s == 5 && l->node_type(n) != NodeType::FLUID)
            l->convert_to_fluid(n, l->mean_neighbour_density(n), Eigen::Vector3d(0.01, 0, 0));
        }
        l->update_geometry();
        ASSERT_TRUE(l->last_geometry_update_incremental() || l == &ref);
      }
      random_wall_velocities(*l, 60 + static_cast<std::uint64_t>(s));
      const ScopedThreads scoped(l == &fast ? 2 : 1);
      l->step();
    }
    const double diff = test::relative_difference(fast, ref);
    EXPECT_LT(diff, 1e-13) << "step " << s;  // round-off, as in expect_kernels_agree
    EXPECT_GT(diff, 0.0) << "identical to the last bit: the test may not compare two kernels";
    EXPECT_EQ(test::relative_difference(fast, serial), 0.0) << "step " << s;
    ASSERT_EQ(fast.boundary_links().size(), ref.boundary_links().size());
    double force_diff = 0.0, force_scale = 0.0;
    for (std::size_t l = 0; l < ref.boundary_links().size(); ++l) {
      force_diff = std::max(
          force_diff,
          (fast.boundary_links()[l].force - ref.boundary_links()[l].force).cwiseAbs().maxCoeff());
      force_scale = std::max(force_scale, ref.boundary_links()[l].force.cwiseAbs().maxCoeff());
      ASSERT_EQ(fast.boundary_links()[l].force, serial.boundary_links()[l].force) << "step " << s;
    }
    EXPECT_LT(force_diff, 1e-13 * force_scale) << "step " << s;
  }
}

TEST(FastKernel, AgreesWithReferenceOnDegenerateDimensions) {
  // One- and two-node periodic dimensions make nodes their own neighbours.
  expect_kernels_agree(Grid(7, 1, 2), 5, 1);
}

}  // namespace
}  // namespace lbmlsm::fluid
