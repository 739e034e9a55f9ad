// Tests 4 and 5: the spring forces of Eq. (9) are −∇ of the elastic energy of Eq. (8); the OpenMP
// kernels are bit-for-bit independent of the thread count; spring forces conserve momentum.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "lbmlsm/solid/lattice_spring_solver.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "solid_test_support.hpp"

namespace lbmlsm::solid {
namespace {

constexpr double kE = 67.5, kRho = 11.25;

// Central differences (LAMMPS fix numdiff style) on a randomly perturbed 4³ network, well into
// the nonlinear regime (displacements up to 0.1 Δx). Step h = 1e-5: truncation error
// h²/6 |∂³E| ~ 1e-9 and round-off ε|E|/h ~ 1e-9 in absolute force units, against forces ~ 1–10.
TEST(SolidForces, EqualMinusEnergyGradientByFiniteDifferences) {
  const SpringNetwork net(test::box_sites(4, 4, 4), Eigen::Vector3d(0.3, -1.7, 2.9), kE, kRho);
  NodeArrays x = test::perturbed(net.reference_positions(), 0.1, 42);
  NodeArrays f;
  net.compute_spring_forces(x, f);
  double f_rms = 0.0;
  for (std::size_t i = 0; i < f.size(); ++i)
    f_rms += f.x[i] * f.x[i] + f.y[i] * f.y[i] + f.z[i] * f.z[i];
  f_rms = std::sqrt(f_rms / (3.0 * f.size()));

  const double h = 1e-5;
  double worst = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    for (int c = 0; c < 3; ++c) {
      std::vector<double>& comp = c == 0 ? x.x : c == 1 ? x.y : x.z;
      const double analytic = c == 0 ? f.x[i] : c == 1 ? f.y[i] : f.z[i];
      const double saved = comp[i];
      comp[i] = saved + h;
      const double e_plus = net.elastic_energy(x);
      comp[i] = saved - h;
      const double e_minus = net.elastic_energy(x);
      comp[i] = saved;
      const double numeric = -(e_plus - e_minus) / (2.0 * h);
      // Relative to the component itself, floored at the rms force (tiny components cannot be
      // resolved to 1e-7 of themselves by a difference of energies of size ~100).
      const double rel = std::abs(numeric - analytic) / std::max(std::abs(analytic), f_rms);
      worst = std::max(worst, rel);
      EXPECT_LT(rel, 1e-7) << "node " << i << " component " << c << ": analytic " << analytic
                           << ", finite difference " << numeric;
    }
  }
  LBMLSM_REPORT("forces vs -grad(energy): worst relative error %.2e (rms force %.3f)", worst,
                f_rms);
}

bool bitwise_equal(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}
bool bitwise_equal(const NodeArrays& a, const NodeArrays& b) {
  return bitwise_equal(a.x, b.x) && bitwise_equal(a.y, b.y) && bitwise_equal(a.z, b.z);
}

// Everything that runs in OpenMP loops, evaluated with 1, 2 and 3 threads (3 > cores moves the
// static-schedule chunk boundaries again): forces, energy, Lanczos estimate, and 10 coupling
// steps of the solver with external forces — all must agree bit for bit.
TEST(SolidForces, ThreadCountIndependentBitForBit) {
  const SpringNetwork net(spherical_shell_sites(12.0, 4.0), Eigen::Vector3d(50.5, 50.25, 49.75), kE,
                          kRho);
  // Large enough for the loops to actually run multithreaded.
  ASSERT_GE(net.node_count(), SpringNetwork::kMinParallelNodes);
  const NodeArrays x = test::perturbed(net.reference_positions(), 0.05, 3);
  struct Result {
    NodeArrays forces, positions, velocities;
    double energy, lambda, kinetic;
    double mean_radial;
  };
  auto run = [&](int threads) {
    omp_set_num_threads(threads);
    Result r;
    net.compute_spring_forces(x, r.forces);
    r.energy = net.elastic_energy(x);
    r.lambda = net.estimate_max_eigenvalue(50);
    LatticeSpringSolver solver(net, 4, 1.0);
    NodeArrays v;
    v.resize(x.size());
    solver.set_state(x, v);
    solver.external_forces() = test::perturbed(v, 0.01, 9);
    for (int n = 0; n < 10; ++n) solver.advance();
    r.positions = solver.positions();
    r.velocities = solver.velocities();
    r.kinetic = solver.kinetic_energy();
    r.mean_radial = solver.observables(net.origin()).mean_radial_displacement;
    return r;
  };
  const int default_threads = omp_get_max_threads();
  const Result one = run(1);
  for (int threads : {2, 3}) {
    const Result many = run(threads);
    EXPECT_TRUE(bitwise_equal(one.forces, many.forces)) << threads << " threads";
    EXPECT_TRUE(bitwise_equal(one.positions, many.positions)) << threads << " threads";
    EXPECT_TRUE(bitwise_equal(one.velocities, many.velocities)) << threads << " threads";
    EXPECT_EQ(std::memcmp(&one.energy, &many.energy, sizeof(double)), 0) << threads;
    EXPECT_EQ(std::memcmp(&one.lambda, &many.lambda, sizeof(double)), 0) << threads;
    EXPECT_EQ(std::memcmp(&one.kinetic, &many.kinetic, sizeof(double)), 0) << threads;
    EXPECT_EQ(std::memcmp(&one.mean_radial, &many.mean_radial, sizeof(double)), 0) << threads;
  }
  omp_set_num_threads(default_threads);
  LBMLSM_REPORT("1 vs 2 vs 3 threads: forces, energy, Lanczos, 40 Verlet steps bitwise equal");
}

// Newton's third law: the two ends of a spring see exactly opposite forces, so Σ_i F_i = 0 up to
// the round-off of summing ~10⁴ terms: |Σ F| ≤ 1e-13 Σ |F|.
TEST(SolidForces, SpringForcesConserveMomentum) {
  const SpringNetwork net(spherical_shell_sites(12.0, 4.0), Eigen::Vector3d(5.0, 6.0, 7.0), kE,
                          kRho);
  const NodeArrays x = test::perturbed(net.reference_positions(), 0.1, 11);
  NodeArrays f;
  net.compute_spring_forces(x, f);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  double abs_sum = 0.0;
  for (std::size_t i = 0; i < f.size(); ++i) {
    sum += Eigen::Vector3d(f.x[i], f.y[i], f.z[i]);
    abs_sum += std::abs(f.x[i]) + std::abs(f.y[i]) + std::abs(f.z[i]);
  }
  LBMLSM_REPORT("momentum: |sum F| / sum|F| = %.2e over %zu nodes", sum.norm() / abs_sum, f.size());
  EXPECT_LT(sum.norm(), 1e-13 * abs_sum);
}

}  // namespace
}  // namespace lbmlsm::solid
