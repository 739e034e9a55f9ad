// FluidGuards (docs/stability.md): each guard fires on its case with a message naming the
// quantity, the node and the remedy, and a healthy coupled run with node creation and
// destruction trips none of them (the mass balance holds to its round-off bound).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "fluid_test_support.hpp"
#include "lbmlsm/common/stability_limits.hpp"
#include "lbmlsm/fluid/collision.hpp"
#include "lbmlsm/fluid/fluid_guards.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"

namespace lbmlsm::fluid {
namespace {

/// Fluid in a radially oscillating shell of LSM nodes (r 6 .. 9 around an off-lattice centre):
/// nodes are created and destroyed every few steps, and the bounce-back moves mass.
struct OscillatingCavity {
  Grid grid{24, 24, 24};
  std::unique_ptr<FluidLattice> lattice;
  std::unique_ptr<ShellCoupling> coupling;
  std::vector<Eigen::Vector3d> offsets;
  Eigen::Vector3d centre{11.6, 12.3, 11.8};
  std::vector<double> x, v;
  CouplingStepReport report;

  OscillatingCavity() {
    lattice = test::make_lattice(test::Kernel::Fast, grid, 1.0, RelaxationParameters{-1.2, -1.0});
    for (int k = -9; k <= 9; ++k)
      for (int j = -9; j <= 9; ++j)
        for (int i = -9; i <= 9; ++i) {
          const double r = std::sqrt(double(i * i + j * j + k * k));
          if (r >= 6.0 && r < 9.0) offsets.emplace_back(i, j, k);
        }
    move(0);
    coupling = std::make_unique<ShellCoupling>(*lattice, x, 3.0, centre);
    coupling->initialize(x.data());
    report = coupling->prepare_step(x.data(), v.data());
  }
  /// s(t) = 1 + 0.04 sin(0.1 t): the inner wall moves by up to 0.24 Δx, at up to 0.024.
  void move(std::int64_t t) {
    const double s = 1.0 + 0.04 * std::sin(0.1 * double(t)), ds = 0.004 * std::cos(0.1 * double(t));
    x.resize(3 * offsets.size());
    v.resize(3 * offsets.size());
    for (std::size_t n = 0; n < offsets.size(); ++n)
      for (int a = 0; a < 3; ++a) {
        x[3 * n + a] = centre[a] + s * offsets[n][a];
        v[3 * n + a] = ds * offsets[n][a];
      }
  }
  /// Coupling step `t`: reclassify at time t, then the lattice step.
  void step(std::int64_t t) {
    move(t);
    report = coupling->prepare_step(x.data(), v.data());
    lattice->step();
  }
  Index a_fluid_node() const {
    for (Index n = 0; n < grid.size(); ++n)
      if (lattice->node_type(n) == NodeType::FLUID) return n;
    return -1;
  }
};

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

// 150 coupled steps with node creation and destruction, checked every 5 steps: no guard fires,
// and the mass balance of CouplingStepReport holds inside the round-off bound.
TEST(FluidGuards, HealthyCoupledRunPassesWithTheMassBalanceInsideItsBound) {
  OscillatingCavity cavity;
  FluidGuards guards(*cavity.lattice, 5);
  guards.reset(0);
  double worst_ratio = 0, worst_drift = 0;
  Index created = 0;
  for (std::int64_t t = 1; t <= 150; ++t) {
    cavity.step(t);
    created += cavity.report.created;
    ASSERT_NO_THROW(guards.after_step(t, cavity.report, false)) << "step " << t;
    const FluidGuardReading& r = guards.last_reading();
    if (r.step == t && r.mass_tolerance > 0) {
      worst_drift = std::max(worst_drift, std::abs(r.mass - r.expected_mass));
      worst_ratio = std::max(worst_ratio, std::abs(r.mass - r.expected_mass) / r.mass_tolerance);
    }
  }
  EXPECT_GT(created, 50);  // the balance was really exercised
  EXPECT_LT(guards.last_reading().max_mach, limits::kMachWarn);
  // The bound is a worst case (no cancellation); the measured drift is far inside it (measured
  // ratio ~1e-3), and the bound itself is ~1e-12 of the mass: a leak of a millionth of a node's
  // mass per check would still be caught.
  EXPECT_LT(worst_ratio, 0.1);
  EXPECT_LT(guards.last_reading().mass_tolerance, 1e-11 * guards.last_reading().mass);
  std::printf("[ mass ] worst |M - M_balance| = %.2e, %.1e of the round-off bound\n", worst_drift,
              worst_ratio);
}

TEST(FluidGuards, MassThatAppearsFromNowhereIsCaught) {
  OscillatingCavity cavity;
  FluidGuards guards(*cavity.lattice, 5);
  guards.reset(0);
  for (std::int64_t t = 1; t <= 12; ++t) {
    cavity.step(t);
    if (t == 8) {  // a "defect": one node gains 1e-7 of mass outside the balance
      const Index node = cavity.a_fluid_node();
      double f[19];
      cavity.lattice->get_distributions(node, f);
      f[0] += 1e-7;
      cavity.lattice->set_distributions(node, f);
    }
    if (t < 10) {
      ASSERT_NO_THROW(guards.after_step(t, cavity.report, false));
      continue;
    }
    const std::string message = error_of([&] { guards.after_step(t, cavity.report, false); });
    EXPECT_NE(message.find("fluid mass drift at step 10"), std::string::npos) << message;
    EXPECT_NE(message.find("round-off bound"), std::string::npos) << message;
    break;
  }
}

TEST(FluidGuards, NegativeDensityNamesTheNodeAndItsPosition) {
  OscillatingCavity cavity;
  FluidGuards guards(*cavity.lattice, 1);
  guards.reset(0);
  cavity.step(1);
  const Index node = cavity.a_fluid_node();
  double f[19];
  equilibrium(-0.01, Eigen::Vector3d::Zero(), f);
  cavity.lattice->set_distributions(node, f);
  const std::string message = error_of([&] { guards.after_step(1, cavity.report, false); });
  const auto c = cavity.grid.coordinates(node);
  EXPECT_NE(message.find("negative density rho = -0.01"), std::string::npos) << message;
  EXPECT_NE(message.find("lattice node " + std::to_string(node) + " (i, j, k) = (" +
                         std::to_string(c[0]) + ", " + std::to_string(c[1]) + ", " +
                         std::to_string(c[2]) + ")"),
            std::string::npos)
      << message;
  EXPECT_NE(message.find("at step 1"), std::string::npos) << message;
  EXPECT_NE(message.find("fluid.shear_viscosity"), std::string::npos) << message;
}

TEST(FluidGuards, NonFiniteDistributionsAreCaught) {
  OscillatingCavity cavity;
  FluidGuards guards(*cavity.lattice, 1);
  guards.reset(0);
  cavity.step(1);
  double f[19];
  const Index node = cavity.a_fluid_node();
  cavity.lattice->get_distributions(node, f);
  f[7] = NAN;
  cavity.lattice->set_distributions(node, f);
  const std::string message = error_of([&] { guards.after_step(1, cavity.report, false); });
  EXPECT_NE(message.find("non-finite density or momentum (NaN/Inf) at lattice node " +
                         std::to_string(node)),
            std::string::npos)
      << message;
}

// Mach = |u|/c_f with c_f = 1/√3: u = 0.07 is Mach 0.121 (warned once), u = 0.25 is Mach 0.433
// (stopped). Equilibria at a chosen velocity on one node: the reading is that node's velocity.
TEST(FluidGuards, MachWarnsOncePastPointOneAndStopsPastPointFour) {
  OscillatingCavity cavity;
  FluidGuards guards(*cavity.lattice, 1);
  guards.reset(0);
  const Index node = cavity.a_fluid_node();
  double f[19];
  cavity.step(1);
  // At the node's own density, so that the mass balance still holds (it is checked first).
  equilibrium(cavity.lattice->density(node), Eigen::Vector3d(0.0, 0.07, 0.0), f);
  cavity.lattice->set_distributions(node, f);
  const std::string warning = guards.after_step(1, cavity.report, false);
  EXPECT_NE(warning.find("warning: Mach number 0.121"), std::string::npos) << warning;
  EXPECT_NE(warning.find("lattice node " + std::to_string(node)), std::string::npos) << warning;
  EXPECT_NEAR(guards.last_reading().max_mach, 0.07 * std::sqrt(3.0), 1e-6);  // f_eq is exact to round-off; u re-read after a step
  // Once only.
  cavity.step(2);
  equilibrium(cavity.lattice->density(node), Eigen::Vector3d(0.0, 0.07, 0.0), f);
  cavity.lattice->set_distributions(node, f);
  EXPECT_EQ(guards.after_step(2, cavity.report, false), "");
  // Past the stop limit.
  cavity.step(3);
  equilibrium(cavity.lattice->density(node), Eigen::Vector3d(0.25, 0.0, 0.0), f);
  cavity.lattice->set_distributions(node, f);
  const std::string message = error_of([&] { guards.after_step(3, cavity.report, false); });
  EXPECT_NE(message.find("fluid guard: Mach number 0.433"), std::string::npos) << message;
  EXPECT_NE(message.find("exceeds the stop limit Mach 0.4"), std::string::npos) << message;
  EXPECT_NE(message.find("at step 3"), std::string::npos) << message;
}

// The pass runs every check_every steps (and when asked): a fault between checks is found at
// the next check, not before — the documented detection delay.
TEST(FluidGuards, ChecksOnlyEveryCheckEveryStepsUnlessAsked) {
  OscillatingCavity cavity;
  FluidGuards guards(*cavity.lattice, 4);
  guards.reset(0);
  cavity.step(1);
  double f[19];
  equilibrium(-0.5, Eigen::Vector3d::Zero(), f);
  cavity.lattice->set_distributions(cavity.a_fluid_node(), f);
  EXPECT_NO_THROW(guards.after_step(1, cavity.report, false));  // not a check step
  EXPECT_THROW(guards.after_step(2, cavity.report, true), Error);  // asked (the last step)
}

}  // namespace
}  // namespace lbmlsm::fluid
