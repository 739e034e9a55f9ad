// The fluid box of a moving capsule and the fluid's initial state (issue 10, "Moving capsules";
// fluid_solver/app/scene_box.cpp, fluid_process.cpp; docs/scenarios.md).
//  - the default box is the cube around the shell extended by the centre's travel bound, clipped
//    at a wall; an explicit box that the exact travel leaves is refused before the run;
//  - the fluid starts at f_eq(ρ_0, v_0) on every fluid node, v_0 = fluid.initial_velocity, else
//    the shell's own initial velocity (shell.initial_velocity, or a prescribed translation's);
//  - the run-time guard stops at the first step an interface LSM node comes within one node of a
//    face, naming the step, the node and the face; until then the centre density follows the
//    capsule.
#include <gtest/gtest.h>
#include <omp.h>

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "fluid_process.hpp"
#include "lbmlsm/common/check.hpp"
#include "lbmlsm/common/scene.hpp"
#include "lbmlsm/fluid/collision.hpp"
#include "scene_box.hpp"

namespace lbmlsm::fluid {
namespace {

/// One OpenMP thread for the scope (restored after): these small lattices gain nothing from
/// threads, and on a loaded CI machine each of the ~10 parallel regions per step can wait a
/// scheduler slice for a descheduled thread (measured 30-40 s instead of 2-4 s at load 9 on 2
/// cores). The results do not depend on the thread count (tested elsewhere).
struct OneThread {
  int saved = omp_get_max_threads();
  OneThread() { omp_set_num_threads(1); }
  ~OneThread() { omp_set_num_threads(saved); }
};


proto::Scenario scene(const std::string& text) {
  return parse_scene(text, "test").scenario();
}

/// The paper's LSM shell b ≤ |X| < a around `centre` (every node an interface node), moved by
/// `shift` and all at velocity `v`.
proto::InterfaceNodes shell_interface(const proto::Scenario& s, const Eigen::Vector3d& v) {
  const double b = s.shell().middle_radius() - 0.5 * s.shell().thickness();
  const double a = b + s.shell().thickness();
  const Eigen::Vector3d c(s.shell().center().x(), s.shell().center().y(), s.shell().center().z());
  proto::InterfaceNodes nodes;
  const int m = static_cast<int>(std::ceil(a));
  std::int64_t id = 0;
  for (int z = -m; z <= m; ++z)
    for (int y = -m; y <= m; ++y)
      for (int x = -m; x <= m; ++x) {
        const double r = std::sqrt(double(x * x + y * y + z * z));
        if (r < b || r >= a) continue;
        nodes.add_node_ids(id++);
        for (double p : {c.x() + x, c.y() + y, c.z() + z}) {
          nodes.add_reference_positions(p);
          nodes.add_initial_positions(p);
        }
        for (int k = 0; k < 3; ++k) nodes.add_initial_velocities(v[k]);
      }
  nodes.set_node_mass(s.shell().density());
  return nodes;
}

constexpr const char* kSmall = "shell { middle_radius: 10 thickness: 4 } fluid { } ";

TEST(SceneBox, DefaultBoxIsTheCubeExtendedByTheTravel) {
  // Cube: ⌈a⌉ = 12, padding 3: half 15, 2·15 + 2 = 32 nodes from floor(C) − 15.
  const Grid rest = scene_grid(scene(std::string(kSmall) + "steps: 1000"));
  EXPECT_EQ(rest.dimensions(), (std::array<int, 3>{32, 32, 32}));
  EXPECT_EQ(rest.origin(), Eigen::Vector3d(-15, -15, -15));
  // v_s = (0.02, −0.01, 0) for 1000 steps: +20 along +x, +10 along −y (momentum conservation:
  // the centre moves at v_s exactly).
  const Grid moving = scene_grid(scene(std::string(kSmall) +
                                       "steps: 1000 shell { initial_velocity { x: 0.02 y: -0.01 } }"));
  EXPECT_EQ(moving.dimensions(), (std::array<int, 3>{52, 42, 32}));
  EXPECT_EQ(moving.origin(), Eigen::Vector3d(-15, -25, -15));
  // Fluid started against the shell: the centre's velocity lies between v_s and v_f.
  const Grid mixed = scene_grid(scene(std::string(kSmall) +
                                      "steps: 1000 shell { initial_velocity { x: 0.02 } } "
                                      "fluid { initial_velocity { x: -0.01 } }"));
  EXPECT_EQ(mixed.dimensions(), (std::array<int, 3>{62, 32, 32}));
  EXPECT_EQ(mixed.origin().x(), -25);
  // A prescribed translation moves exactly by velocity × steps.
  const Grid prescribed = scene_grid(scene(
      std::string(kSmall) +
      "steps: 400 shell { model: PRESCRIBED prescribed { kind: TRANSLATION velocity { z: -0.05 } } }"));
  EXPECT_EQ(prescribed.dimensions(), (std::array<int, 3>{32, 32, 52}));
  EXPECT_EQ(prescribed.origin().z(), -35);
}

TEST(SceneBox, PaperImpactBoxIsClippedAtTheWall) {
  // R = 50, h = 10, wall at −58, v0 = −0.02 towards it, 3000 steps: the cube spans [−58, 59]
  // (118 nodes); along x the centre may move u·T = 60 either way (energy bound), towards the
  // wall only to two nodes below it: [−60, 119] = 180 nodes; y, z unchanged (momentum).
  const Grid g = scene_grid(scene("steps: 3000 shell { initial_velocity { x: -0.02 } } fluid { } "
                                  "wall { kind: HARD position: -58 }"));
  EXPECT_EQ(g.dimensions(), (std::array<int, 3>{180, 118, 118}));
  EXPECT_EQ(g.origin(), Eigen::Vector3d(-60, -58, -58));
  EXPECT_EQ(g.size(), 2506320);  // vs 118³ = 1 643 032 at rest (+52.5 %)
}

TEST(SceneBox, ExplicitBoxThatTheExactTravelLeavesIsRefused) {
  const std::string box = "fluid { box { origin { x: -14 y: -14 z: -14 } nx: 40 ny: 29 nz: 29 } } ";
  // x ∈ [−14, 25]: the shell (a = 12) plus one node of margin fits up to a centre at x = 12,
  // i.e. 600 steps at 0.02, not 650.
  EXPECT_NO_THROW(scene_grid(scene(std::string(kSmall) + box +
                                   "steps: 600 shell { initial_velocity { x: 0.02 } }")));
  try {
    scene_grid(scene(std::string(kSmall) + box + "steps: 650 shell { initial_velocity { x: 0.02 } }"));
    FAIL() << "a box the capsule certainly leaves was accepted";
  } catch (const SceneFieldError& e) {
    EXPECT_EQ(e.path(), (std::vector<std::string>{"fluid", "box"}));
    const std::string what = e.what();
    EXPECT_NE(what.find("after the run: the capsule translates by (13, 0, 0) in 650 steps"),
              std::string::npos) << what;
    EXPECT_NE(what.find("the box spans [-14, 25]"), std::string::npos) << what;
  }
  // With a wall the travel along x is only bounded, not known: accepted (the guard watches).
  EXPECT_NO_THROW(scene_grid(scene(std::string(kSmall) + box +
                                   "steps: 650 shell { initial_velocity { x: 0.02 } } wall { }")));
  // At t = 0 already outside: refused as before.
  EXPECT_THROW(scene_grid(scene(std::string(kSmall) +
                                "fluid { box { origin { x: -12 y: -14 z: -14 } nx: 40 ny: 29 nz: 29 } }")),
               SceneFieldError);
}

/// max over fluid nodes |f_i − f_eq,i(ρ_0, v)|.
double max_deviation(FluidLattice& lattice, const Eigen::Vector3d& v) {
  std::array<double, 19> feq{}, f{};
  equilibrium(lattice.reference_density(), v, feq.data());
  double worst = 0;
  for (Index n = 0; n < lattice.grid().size(); ++n) {
    if (lattice.node_type(n) != NodeType::FLUID) continue;
    lattice.get_distributions(n, f.data());
    for (int i = 0; i < 19; ++i) worst = std::max(worst, std::abs(f[i] - feq[i]));
  }
  return worst;
}

TEST(FluidInitialState, EquilibriumAtTheCapsuleVelocityOnEveryFluidNode) {
  const OneThread one_thread;
  struct Case {
    const char* text;
    Eigen::Vector3d shell_v, fluid_v;
  };
  const Case cases[] = {
      {"shell { initial_velocity { x: 0.02 y: -0.005 } } fluid { density: 1.3 }",
       {0.02, -0.005, 0}, {0.02, -0.005, 0}},
      {"shell { initial_velocity { x: 0.02 } } fluid { initial_velocity { y: 0.01 } }",
       {0.02, 0, 0}, {0, 0.01, 0}},
      {"shell { model: PRESCRIBED prescribed { kind: TRANSLATION velocity { z: 0.03 } } }",
       {0, 0, 0.03}, {0, 0, 0.03}},
      {"shell { model: PRESCRIBED prescribed { kind: RADIAL_OSCILLATION amplitude: 0.01 "
       "angular_frequency: 0.1 } initial_velocity { x: 0.02 } }",  // ignored by the motion law
       {0, 0, 0}, {0, 0, 0}},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.text);
    const proto::Scenario s = scene(std::string(kSmall) + "steps: 10 " + c.text);
    EXPECT_EQ(shell_initial_velocity(s), c.shell_v);
    EXPECT_EQ(fluid_initial_velocity(s), c.fluid_v);
    FluidModel model(s, shell_interface(s, c.shell_v));
    // The same f_eq (Eq. 3) evaluation: bit-identical.
    EXPECT_EQ(max_deviation(model.lattice(), c.fluid_v), 0.0);
    const proto::FluidObservables o = model.observables();
    const double rho0 = s.fluid().density();
    const auto N = static_cast<double>(model.lattice().fluid_node_count());
    // Sums over ~2000 nodes of O(1) terms: round-off ~1e-13 relative; bound 1e-12.
    EXPECT_NEAR(o.fluid_mass(), rho0 * N, 1e-12 * rho0 * N);
    const Eigen::Vector3d P(o.fluid_momentum().x(), o.fluid_momentum().y(), o.fluid_momentum().z());
    EXPECT_LT((P - rho0 * N * c.fluid_v).norm(), 1e-12 * rho0 * N * 0.03);
    EXPECT_NEAR(o.kinetic_energy(), 0.5 * rho0 * N * c.fluid_v.squaredNorm(), 1e-12 * rho0 * N * 1e-3);
  }
}

TEST(BoxGuard, StopsAtTheFirstStepAnInterfaceNodeComesWithinOneNodeOfAFace) {
  const OneThread one_thread;
  // Shell at rest by its motion law (nothing certain to refuse), driven here by hand along +x at
  // 0.1 per step (the fluid started at that velocity: the uniform state is then exact) in a box
  // x ∈ [−14, 24]: the front node (x = 11.x at the start, |X| < a = 12) passes x = 23 (one node
  // inside the face x = 24) after the travel 23 − max X.
  const proto::Scenario s = scene(std::string(kSmall) +
                                  "steps: 200 shell { model: PRESCRIBED } "
                                  "fluid { initial_velocity { x: 0.1 } "
                                  "box { origin { x: -14 y: -14 z: -14 } nx: 39 ny: 29 nz: 29 } }");
  const Eigen::Vector3d v(0.1, 0, 0);
  proto::InterfaceNodes interface = shell_interface(s, Eigen::Vector3d::Zero());
  FluidModel model(s, interface);
  const int n = interface.node_ids_size();
  double front = -1e300;
  for (int k = 0; k < n; ++k) front = std::max(front, interface.initial_positions(3 * k));
  // First step whose positions put the front beyond 23: 0.25 t > 23 − front.
  const int expected = static_cast<int>(std::floor((23.0 - front) / 0.1)) + 1;
  std::vector<double> x(3 * n), u(3 * n), f(3 * n);
  for (int step = 1; step <= 200; ++step) {
    for (int k = 0; k < n; ++k)
      for (int a = 0; a < 3; ++a) {
        x[3 * k + a] = interface.initial_positions(3 * k + a) + v[a] * step;
        u[3 * k + a] = v[a];
      }
    if (step < expected) {
      ASSERT_NO_THROW(model.step(x.data(), u.data(), f.data())) << "step " << step;
      // The centre density follows the capsule (before, the node at the start centre was
      // covered by the back wall after ~8 nodes of travel and the density became NaN).
      if (step % 10 == 0) {  // once covered, the start node would stay SOLID: NaN from then on
        ASSERT_TRUE(std::isfinite(model.observables().center_density())) << "step " << step;
      }
      continue;
    }
    try {
      model.step(x.data(), u.data(), f.data());
      FAIL() << "the guard did not fire at step " << step;
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("leaves the fluid box at step " + std::to_string(expected) + ":"),
                std::string::npos) << what;
      EXPECT_NE(what.find("box face x = 24 (moving +x; the box spans x in [-14, 24])"),
                std::string::npos) << what;
      EXPECT_NE(what.find("Enlarge fluid.box along x"), std::string::npos) << what;
    }
    break;
  }
  EXPECT_GT(expected, 100);  // travel ≥ 10 nodes: the centre tracking was exercised
}

TEST(FluidObservables, MeanLinkRadiusFollowsTheLinksAsTheGeometryChanges) {
  // observables() reads the link midpoints from a copy that it refreshes when the lattice's
  // geometry version changes. A shell driven along +x at 0.1 per step changes the geometry every
  // few steps: each step's mean link radius must be that of the current links about the current
  // centre (C = the start centre + the travel, to round-off), not that of stale midpoints (off
  // by up to the travel since the copy, ≥ 0.1). Here every geometry change also changes the link
  // count, so the count check alone would refresh the copy too; the version covers the rest.
  const OneThread one_thread;
  const proto::Scenario s = scene(std::string(kSmall) +
                                  "steps: 40 shell { model: PRESCRIBED } "
                                  "fluid { initial_velocity { x: 0.1 } "
                                  "box { origin { x: -14 y: -14 z: -14 } nx: 39 ny: 29 nz: 29 } }");
  const Eigen::Vector3d v(0.1, 0, 0), c0 = Eigen::Vector3d::Zero();  // kSmall's centre
  const proto::InterfaceNodes interface = shell_interface(s, Eigen::Vector3d::Zero());
  FluidModel model(s, interface);
  const int n = interface.node_ids_size();
  std::vector<double> x(3 * n), u(3 * n), f(3 * n);
  const std::uint64_t version0 = model.lattice().geometry_version();
  for (int step = 1; step <= 40; ++step) {
    for (int k = 0; k < n; ++k)
      for (int a = 0; a < 3; ++a) {
        x[3 * k + a] = interface.initial_positions(3 * k + a) + v[a] * step;
        u[3 * k + a] = v[a];
      }
    model.step(x.data(), u.data(), f.data());
    const proto::FluidObservables o = model.observables();
    const auto& links = model.lattice().boundary_links();
    double sum = 0;
    for (const BoundaryLink& link : links) sum += (link.midpoint - (c0 + v * step)).norm();
    const double direct = sum / static_cast<double>(links.size());
    ASSERT_EQ(o.boundary_links(), static_cast<std::int64_t>(links.size())) << "step " << step;
    // ~1000 links of radius ~10: round-off of the sums and of C ~1e-12; bound 1e-9.
    ASSERT_NEAR(o.mean_link_radius(), direct, 1e-9) << "step " << step;
  }
  EXPECT_GE(model.lattice().geometry_version() - version0, 5u);  // the copy was refreshed (8 times)
}

}  // namespace
}  // namespace lbmlsm::fluid
