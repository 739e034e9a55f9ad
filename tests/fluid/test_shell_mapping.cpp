// ShellCoupling mapping between the LSM nodes and the boundary links (paper Sec. II C): the wall
// velocities of Eq. (13) (uniform motion exact, rotation within |ω| D), the force spreading of
// Eq. (16) (total conserved, equal to brute force, independent of the thread count), the fast
// path against the reference path, and a cutoff D too small to map every link refused.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "fluid_test_support.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"
#include "shell_test_support.hpp"

namespace lbmlsm::fluid {
namespace {

// The shell set-up (shell_test_support.hpp) and the lattice helpers (fluid_test_support.hpp).
using namespace test;

// ---- Eq. (13) ------------------------------------------------------------------------------

TEST(ShellCoupling, WallVelocityUniformExactRotationWithinBound) {
  const Grid grid(40, 40, 40);
  auto lattice = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
  const double D = 5.0;
  Motion m{Eigen::Vector3d(19.6, 20.3, 19.8)};
  const auto offsets = shell_offsets(10.0, 10.0 + D + 2.0);
  std::vector<double> x, v;
  apply(m, offsets, x, v);
  ShellCoupling coupling(*lattice, x, D, m.centre);
  coupling.initialize(x.data());

  // Uniform U: every link gets U to round-off.
  m.velocity = Eigen::Vector3d(0.013, -0.021, 0.007);
  apply(m, offsets, x, v);
  coupling.prepare_step(x.data(), v.data());
  double worst = 0;
  for (const BoundaryLink& l : lattice->boundary_links())
    worst = std::max(worst, (l.wall_velocity - m.velocity).norm() / m.velocity.norm());
  EXPECT_LT(worst, 1e-14);  // round-off of sums of ~300 terms
  std::printf("[ uniform ] max |v_b - U| / |U| = %.2e over %zu links\n", worst,
              lattice->boundary_links().size());
  EXPECT_GT(lattice->boundary_links().size(), 4000u);

  // Rigid rotation ω × X: the inverse-square average of a linear field is the field at the
  // weighted centroid x̄_b of the nodes within D, so v_b = ω × (x̄_b − c) and the error
  // |v_b − ω × (r_b − c)| = |ω × (x̄_b − r_b)| ≤ |ω| |x̄_b − r_b| ≤ |ω| D (x̄_b lies in the ball).
  m.velocity.setZero();
  m.omega = Eigen::Vector3d(0.001, -0.002, 0.0015);
  apply(m, offsets, x, v);
  coupling.prepare_step(x.data(), v.data());
  double identity = 0, err_ratio = 0, centroid_offset = 0;
  for (const BoundaryLink& l : lattice->boundary_links()) {
    Eigen::Vector3d centroid;
    bool found = false;
    const Eigen::Vector3d brute = brute_eq13(l.midpoint, x, v, D, &centroid, &found);
    ASSERT_TRUE(found);
    identity = std::max(identity, (l.wall_velocity - m.omega.cross(centroid - m.centre)).norm());
    identity = std::max(identity, (l.wall_velocity - brute).norm());
    const double err = (l.wall_velocity - m.omega.cross(l.midpoint - m.centre)).norm();
    err_ratio = std::max(err_ratio, err / (m.omega.norm() * D));
    centroid_offset = std::max(centroid_offset, (centroid - l.midpoint).norm());
  }
  EXPECT_LT(identity, 1e-15);  // |ω|·|r| ~ 3e-2: ~1e-14 relative
  std::printf("[ rotation ] max |v_b - w x (xbar_b - c)|, |v_b - brute force| = %.2e\n", identity);
  EXPECT_LE(err_ratio, 1.0);
  EXPECT_LE(centroid_offset, D);
  std::printf("[ rotation ] max |v_b - w x (r_b - c)| / (|w| D) = %.4f; max |xbar_b - r_b| = %.4f\n",
              err_ratio, centroid_offset);
  // The centroid lies on the solid side of r_b, about one spacing away for D = 5.
  EXPECT_GT(centroid_offset, 0.5);
  EXPECT_LT(centroid_offset, 3.0);
}

// ---- Eq. (16) and thread determinism ------------------------------------------------------------

TEST(ShellCoupling, SpreadForcesConserveTotalAndAreThreadIndependent) {
  const ShellRun one = run_shell(1, false, 5, 1.0, true);
  const ShellRun two = run_shell(2, false, 5, 1.0, true);
  expect_bit_identical(one, two, "1 and 2 threads");
  // The motion created and destroyed nodes (the forces are not trivially from a static wall).
  Index created = 0, destroyed = 0;
  for (const auto& r : one.reports) {
    created += r.created;
    destroyed += r.destroyed;
  }
  EXPECT_GT(created, 0);
  EXPECT_GT(destroyed, 0);
}

TEST(ShellCoupling, FastMappingEqualsReferenceToRoundOff) {
  // The two MappingPaths sum the same terms of Eqs. (13) and (16) in other groupings (lanes by
  // internal index mod 8 instead of mod 4, fused multiply-adds), so they differ by round-off
  // only; the differences feed back through the fluid over the steps. Measured over 4 steps of
  // the breathing, drifting, rotating shell: max |dv_b| / max |v_b| = 9.0e-16, max |dF_j| /
  // max |F_j| = 5.1e-16; bounds 1e-14 (sums of ~300 terms of one sign, ~300 ulp of the largest
  // term at most; a wrong weight, node set or normalisation moves them by > 1e-6).
  const int steps = 4;
  const ShellRun fast = run_shell(2, false, steps, 1.0, false, MappingPath::Fast);
  const ShellRun reference = run_shell(2, false, steps, 1.0, false, MappingPath::Reference);
  double dv = 0, vmax = 0, df = 0, fmax = 0;
  for (int s = 0; s < steps; ++s) {
    const auto u = static_cast<std::size_t>(s);
    ASSERT_EQ(fast.wall_velocities[u].size(), reference.wall_velocities[u].size());
    for (std::size_t l = 0; l < fast.wall_velocities[u].size(); ++l) {
      dv = std::max(dv, (fast.wall_velocities[u][l] - reference.wall_velocities[u][l])
                            .cwiseAbs()
                            .maxCoeff());
      vmax = std::max(vmax, reference.wall_velocities[u][l].cwiseAbs().maxCoeff());
    }
    for (std::size_t j = 0; j < fast.forces[u].size(); ++j) {
      df = std::max(df, std::abs(fast.forces[u][j] - reference.forces[u][j]));
      fmax = std::max(fmax, std::abs(reference.forces[u][j]));
    }
  }
  std::printf("[ fast vs reference ] max |dv_b| / max |v_b| = %.2e, max |dF_j| / max |F_j| = %.2e\n",
              dv / vmax, df / fmax);
  EXPECT_GT(vmax, 0.0);
  EXPECT_GT(fmax, 0.0);
  EXPECT_LT(dv, 1e-14 * vmax);
  EXPECT_LT(df, 1e-14 * fmax);
}

// ---- the cutoff D --------------------------------------------------------------------------------

TEST(ShellCoupling, RefusesCutoffTooSmallForTheLattice) {
  const Grid grid(30, 30, 30);
  auto lattice = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
  Motion m{Eigen::Vector3d(14.7, 15.2, 14.9)};
  const auto offsets = shell_offsets(10.0, 13.0);
  std::vector<double> x, v;
  apply(m, offsets, x, v);
  ShellCoupling coupling(*lattice, x, 0.4, m.centre);
  coupling.initialize(x.data());
  EXPECT_FALSE(coupling.unmapped_links().empty());
  try {
    coupling.prepare_step(x.data(), v.data());
    ADD_FAILURE() << "unmapped links were accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("D is too small"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lbmlsm::fluid
