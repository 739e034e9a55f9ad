// SolidGuards (docs/stability.md): each guard fires on its case with a message naming the
// quantity, the node and the remedy; a healthy breathing shell trips none, and energy that the
// external forces put in is budgeted (a shell pushed by a force may gain more than 10× its
// initial energy without tripping the energy guard).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numeric>
#include <string>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/common/stability_limits.hpp"
#include "lbmlsm/solid/lattice_spring_solver.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "lbmlsm/solid/solid_guards.hpp"
#include "lbmlsm/solid/time_step_stability.hpp"

namespace lbmlsm::solid {
namespace {

/// R = 6, h = 2 (E = 67.5, ρ_s = 11.25, the paper's in-vacuo shell, small), 4 substeps.
LatticeSpringSolver small_shell() {
  SpringNetwork network(spherical_shell_sites(6.0, 2.0), Eigen::Vector3d::Zero(), 67.5, 11.25);
  return LatticeSpringSolver(std::move(network), 4, 1.0);
}

std::vector<std::int64_t> all_nodes(const LatticeSpringSolver& s) {
  std::vector<std::int64_t> ids(s.network().node_count());
  std::iota(ids.begin(), ids.end(), 0);
  return ids;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(SolidGuards, HealthyBreathingShellPasses) {
  LatticeSpringSolver solver = small_shell();
  solver.apply_radial_strain(Eigen::Vector3d::Zero(), 0.05);
  SolidGuards guards(solver, {}, 10);
  guards.reset(0);
  const double e0 = guards.last_reading().energy;
  EXPECT_NEAR(guards.last_reading().max_strain, 0.05, 1e-12);  // every spring stretched by ε
  for (std::int64_t t = 1; t <= 200; ++t) {
    solver.advance();
    ASSERT_NO_THROW(guards.after_step(t, false)) << "step " << t;
  }
  // Velocity Verlet conserves the energy to O((ω dt)²) oscillations: within 5 % here.
  EXPECT_NEAR(guards.last_reading().energy / e0, 1.0, 0.05);
  EXPECT_EQ(guards.last_reading().energy_input, e0);
}

TEST(SolidGuards, SpringStrainPastTheLimitNamesTheSpring) {
  LatticeSpringSolver solver = small_shell();
  SolidGuards guards(solver, {}, 1);
  guards.reset(0);
  NodeArrays x = solver.positions(), v = solver.velocities();
  x.x[17] += 0.6;  // the {100} springs of node 17 along x: strain 0.6 (or 0.6/1 compressed)
  solver.set_state(x, v);
  const std::string message = error_of([&] { guards.after_step(1, false); });
  EXPECT_NE(message.find("solid guard: spring strain |l - l0|/l0 = 0.6"), std::string::npos) << message;
  EXPECT_NE(message.find("exceeds 0.5"), std::string::npos) << message;
  EXPECT_NE(message.find("LSM node"), std::string::npos) << message;
  EXPECT_TRUE(guards.last_reading().strain_node == 17 || guards.last_reading().strain_neighbour == 17);
  EXPECT_NE(message.find("at step 1"), std::string::npos) << message;
  EXPECT_NE(message.find("shell.young_modulus"), std::string::npos) << message;
}

TEST(SolidGuards, EnergyFromNowhereIsCaughtButWorkIsBudgeted) {
  // (a) Energy injected outside any force (velocities set between checks): stopped.
  {
    LatticeSpringSolver solver = small_shell();
    solver.apply_radial_strain(Eigen::Vector3d::Zero(), 0.01);
    SolidGuards guards(solver, {}, 1);
    guards.reset(0);
    const double e0 = guards.last_reading().energy;
    const double mass = solver.network().node_mass() * static_cast<double>(solver.network().node_count());
    solver.set_uniform_velocity(Eigen::Vector3d(std::sqrt(2.0 * 20.0 * e0 / mass), 0, 0));  // KE = 20 E0
    const std::string message = error_of([&] { guards.after_step(1, false); });
    EXPECT_NE(message.find("solid guard: the shell's energy (kinetic + elastic)"), std::string::npos) << message;
    EXPECT_NE(message.find("exceeds 10 x the energy put in"), std::string::npos) << message;
    EXPECT_NE(message.find("fastest node is LSM node"), std::string::npos) << message;
    EXPECT_NE(message.find("shell.density"), std::string::npos) << message;
  }
  // (b) A uniform external force accelerates the shell from rest: its kinetic energy grows far
  // past 10 × the initial energy (zero), all of it the work Σ F·Δx, so nothing fires, and the
  // budget equals the kinetic energy (KE = W for a rigid translation, exact up to Verlet's
  // O(dt²) = 0 for constant acceleration: measured to 1e-12).
  {
    LatticeSpringSolver solver = small_shell();
    SolidGuards guards(solver, all_nodes(solver), 5);
    guards.reset(0);
    std::vector<double> forces(3 * solver.network().node_count(), 0.0);
    for (std::size_t k = 0; k < forces.size(); k += 3) forces[k] = 1e-3;
    for (std::int64_t t = 1; t <= 20; ++t) {
      guards.load_forces(t, forces.data(), solver.external_forces());
      solver.advance();
      ASSERT_NO_THROW(guards.after_step(t, false)) << "step " << t;
    }
    const SolidGuardReading& r = guards.last_reading();
    EXPECT_GT(r.energy, 1e3 * limits::kEnergyFloorPerNode * static_cast<double>(solver.network().node_count()));
    EXPECT_NEAR(r.energy_input / r.energy, 1.0, 1e-9);
  }
}

// load_forces() copies the forces and forms the F·x terms in parallel, then sums the terms
// serially: the work budget must have the bits of the plain serial loop (written out here), on
// a shell large enough for the threaded path, with forces on a sorted subset of the nodes.
TEST(SolidGuards, WorkBudgetHasTheBitsOfTheSerialSum) {
  SpringNetwork network(spherical_shell_sites(12.0, 4.0), Eigen::Vector3d::Zero(), 67.5, 11.25);
  LatticeSpringSolver solver(std::move(network), 4, 1.0);
  solver.apply_radial_strain(Eigen::Vector3d::Zero(), 0.01);
  std::vector<std::int64_t> ids;
  for (std::size_t i = 0; i < solver.network().node_count(); ++i)
    if (i % 3 != 1) ids.push_back(static_cast<std::int64_t>(i));  // two nodes in three
  ASSERT_GE(ids.size(), SpringNetwork::kMinParallelNodes);
  SolidGuards guards(solver, ids, 1);
  guards.reset(0);
  const auto serial_dot = [&](const NodeArrays& f, const double* forces) {
    const NodeArrays& x = solver.positions();
    double dot = 0.0;
    for (std::size_t k = 0; k < ids.size(); ++k) {
      const auto i = static_cast<std::size_t>(ids[k]);
      if (forces == nullptr) {
        dot += f.x[i] * x.x[i] + f.y[i] * x.y[i] + f.z[i] * x.z[i];
      } else {
        dot += forces[3 * k] * x.x[i] + forces[3 * k + 1] * x.y[i] + forces[3 * k + 2] * x.z[i];
      }
    }
    return dot;
  };
  double input = guards.last_reading().energy, start = 0.0;
  std::vector<double> forces(3 * ids.size());
  for (std::int64_t t = 1; t <= 6; ++t) {
    for (std::size_t k = 0; k < forces.size(); ++k)
      forces[k] = 1e-4 * std::sin(0.37 * static_cast<double>(k) + static_cast<double>(t));
    const double work = serial_dot(solver.external_forces(), nullptr) - start;
    if (work > 0) input += work;
    start = serial_dot(solver.external_forces(), forces.data());
    guards.load_forces(t, forces.data(), solver.external_forces());
    solver.advance();
    guards.after_step(t, false);
    const double pending = serial_dot(solver.external_forces(), nullptr) - start;
    const double expected = input + std::max(0.0, pending);
    EXPECT_EQ(guards.last_reading().energy_input, expected) << "step " << t;
  }
}

// The per-step wall-speed guard on the force (interface) nodes: |v| = 0.3 is Mach 0.52 of the
// fluid, caught at the next force load, before the solid advances further.
TEST(SolidGuards, WallSpeedPastTheMachLimitIsCaughtAtTheNextStep) {
  LatticeSpringSolver solver = small_shell();
  std::vector<std::int64_t> ids = {3, 40, 41};
  SolidGuards guards(solver, ids, 1000);
  guards.reset(0);
  std::vector<double> forces(9, 0.0);
  guards.load_forces(1, forces.data(), solver.external_forces());
  solver.advance();
  guards.after_step(1, false);
  NodeArrays x = solver.positions(), v = solver.velocities();
  v.z[40] = -0.3;
  solver.set_state(x, v);
  const std::string message = error_of([&] { guards.load_forces(2, forces.data(), solver.external_forces()); });
  EXPECT_NE(message.find("solid guard: wall speed |v| = 0.3 = Mach 0.519"), std::string::npos) << message;
  EXPECT_NE(message.find("interface LSM node 40"), std::string::npos) << message;
  EXPECT_NE(message.find("after step 1"), std::string::npos) << message;
  EXPECT_NE(message.find("added-mass instability"), std::string::npos) << message;
}

TEST(SolidGuards, NonFiniteStateIsCaught) {
  LatticeSpringSolver solver = small_shell();
  SolidGuards guards(solver, {}, 1);
  guards.reset(0);
  NodeArrays x = solver.positions(), v = solver.velocities();
  v.y[5] = NAN;
  solver.set_state(x, v);
  const std::string message = error_of([&] { guards.after_step(3, false); });
  EXPECT_NE(message.find("solid guard: non-finite position or velocity (NaN/Inf) at LSM node 5"),
            std::string::npos)
      << message;
  EXPECT_NE(message.find("at step 3"), std::string::npos) << message;
}

}  // namespace
}  // namespace lbmlsm::solid
