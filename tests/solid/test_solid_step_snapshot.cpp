// SolidStepSnapshot (solid_solver/app): a coupling step repeated from the restored start state
// is the same computation as the first one, bit for bit — what implicit coupling's
// sub-iterations rely on (docs/protocol.md, "Sub-iterations"). With and without a wall (whose
// per-node force carries Eq. 19's switch state and whose adaptive substeps depend on the state).
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <vector>

#include "lbmlsm/solid/lattice_spring_solver.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "lbmlsm/solid/solid_guards.hpp"
#include "lbmlsm/solid/time_step_stability.hpp"
#include "solid_step_snapshot.hpp"

namespace lbmlsm::solid {
namespace {

/// R = 6, h = 2, E = 67.5, rho_s = 11.25, 4 substeps, 0.5 % initial strain; with `wall` an
/// adhesive wall close enough that the outer nodes feel it (adaptive substeps).
LatticeSpringSolver shell(bool wall) {
  SpringNetwork network(spherical_shell_sites(6.0, 2.0), Eigen::Vector3d::Zero(), 67.5, 11.25);
  const double omega_max = check_stability(network, 0, 1.0).omega_max;
  LatticeSpringSolver solver(std::move(network), 4, 1.0);
  solver.apply_radial_strain(Eigen::Vector3d::Zero(), 0.005);
  solver.set_uniform_velocity(Eigen::Vector3d(-0.02, 0, 0));
  if (wall) solver.set_wall(WallForce(WallForce::Kind::kAdhesive, -6.8, 0.2, 1.0, -5.0), omega_max, true);
  return solver;
}

/// Forces on every node (node-major), different for each `seed`.
std::vector<double> forces(const LatticeSpringSolver& s, int seed) {
  std::vector<double> f(3 * s.network().node_count());
  for (std::size_t i = 0; i < f.size(); ++i) f[i] = 1e-3 * std::sin(0.37 * static_cast<double>(i) + seed);
  return f;
}

void expect_same(const NodeArrays& a, const NodeArrays& b, const char* what, int step) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a.x[i], b.x[i]) << what << " node " << i << " step " << step;
    ASSERT_EQ(a.y[i], b.y[i]) << what << " node " << i << " step " << step;
    ASSERT_EQ(a.z[i], b.z[i]) << what << " node " << i << " step " << step;
  }
}

TEST(SolidStepSnapshot, RepeatedStepIsBitIdenticalToTheFirst) {
  for (bool wall : {false, true}) {
    SCOPED_TRACE(wall ? "with an adhesive wall" : "no wall");
    LatticeSpringSolver plain = shell(wall), repeated = shell(wall);
    std::vector<std::int64_t> ids(plain.network().node_count());
    std::iota(ids.begin(), ids.end(), 0);
    SolidGuards plain_guards(plain, ids, 7), repeated_guards(repeated, ids, 7);
    plain_guards.reset(0);
    repeated_guards.reset(0);
    SolidStepSnapshot snapshot;
    for (int step = 1; step <= 30; ++step) {
      const std::vector<double> f = forces(plain, step);
      plain_guards.load_forces(step, f.data(), plain.external_forces());
      plain.advance();
      plain_guards.after_step(step, false);
      // The same step, first with other forces (an iteration the coupler rejects), then
      // restored and computed with the accepted ones.
      snapshot.save(repeated, repeated_guards, step - 1);
      const std::vector<double> other = forces(repeated, 1000 + step);
      repeated_guards.load_forces(step, other.data(), repeated.external_forces());
      repeated.advance();
      repeated_guards.after_step(step, false);
      snapshot.restore(repeated, repeated_guards);
      EXPECT_EQ(snapshot.steps_done(), step - 1);
      repeated_guards.load_forces(step, f.data(), repeated.external_forces());
      repeated.advance();
      repeated_guards.after_step(step, false);
      expect_same(plain.positions(), repeated.positions(), "position", step);
      expect_same(plain.velocities(), repeated.velocities(), "velocity", step);
      ASSERT_EQ(plain.lsm_steps(), repeated.lsm_steps());
      ASSERT_EQ(plain.wall_forces(), repeated.wall_forces());
      // The guards' budget counts the accepted step's work once.
      ASSERT_EQ(plain_guards.last_reading().energy_input, repeated_guards.last_reading().energy_input);
    }
    if (wall) {  // the wall did add substeps: its path was taken
      EXPECT_GT(plain.lsm_steps(), 4 * 30);
    }
  }
}

}  // namespace
}  // namespace lbmlsm::solid
