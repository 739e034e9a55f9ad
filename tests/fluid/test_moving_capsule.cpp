// A fluid-filled capsule in rigid translation (issue 10, "Moving capsules"): the fluid that
// moves with its shell, node creation at the front of the cavity and destruction at its back.
//
// Oracle (independent of the code under test, derived from Eqs. 3, 12, 14, 15): the uniform
// state f = f_eq(ρ_0, v_0) is an exact fixed point of a cavity whose walls all move at v_0.
//  - collision leaves f_eq unchanged (Eqs. 5–6);
//  - free streaming of a uniform state is the identity;
//  - at a link, Eq. (12) returns f_k = f_eq,i(ρ_0, v_0) − 2 ρ_0 a_i e_i·v_0 / c_f², and the odd
//    part of f_eq is ρ_0 a_i e_i·v_0 / c_f², so f_k = f_eq,−i(ρ_0, v_0): the equilibrium value;
//  - a created node gets f_eq(mean density of its fluid neighbours = ρ_0, Eq. 13 velocity = v_0).
// So the fluid stays f_eq(ρ_0, v_0) on every fluid node to round-off through any number of node
// creations and destructions, its mean velocity is v_0, and the total link force F̄_b
// (Eq. 15) — Σ_b ρ_0 a_i ((e_i·v_0)²/c_f⁴ − v_0²/c_f²) e_i, even in e_i — sums to zero over a closed
// cavity (every interior pair cancels, as the rest momentum does): shell + fluid exchange no
// momentum. Node counting: the node types at a shift s + 1 node along x are those at s moved by
// one node, so over a whole-node travel L every x-column of the cavity gains L nodes at its front
// and loses L at its back: created = destroyed = L × (columns that hold fluid).
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <set>
#include <vector>

#include "fluid_test_support.hpp"
#include "lbmlsm/fluid/collision.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"
#include "shell_test_support.hpp"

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

using test::Kernel;
using test::make_lattice;
using test::shell_offsets;

struct Rigid {
  std::vector<double> x, v;
};

Rigid translated(const std::vector<Eigen::Vector3d>& offsets, const Eigen::Vector3d& centre,
                 const Eigen::Vector3d& v0, double t) {
  Rigid r;
  r.x.resize(3 * offsets.size());
  r.v.resize(3 * offsets.size());
  for (std::size_t j = 0; j < offsets.size(); ++j)
    for (int a = 0; a < 3; ++a) {
      r.x[3 * j + a] = centre[a] + v0[a] * t + offsets[j][a];
      r.v[3 * j + a] = v0[a];
    }
  return r;
}

/// max over fluid nodes and directions |f_i − f_eq,i(ρ_0, v_0)| / f_eq,i.
double deviation_from_uniform(const FluidLattice& lattice, const Eigen::Vector3d& v0) {
  std::array<double, D3Q19::Q> feq{}, f{};
  equilibrium(lattice.reference_density(), v0, feq.data());
  double worst = 0;
  for (Index n = 0; n < lattice.grid().size(); ++n) {
    if (lattice.node_type(n) != NodeType::FLUID) continue;
    lattice.get_distributions(n, f.data());
    for (int i = 0; i < D3Q19::Q; ++i)
      worst = std::max(worst, std::abs(f[static_cast<std::size_t>(i)] - feq[static_cast<std::size_t>(i)]) /
                                  feq[static_cast<std::size_t>(i)]);
  }
  return worst;
}

class TranslatingCapsule : public ::testing::TestWithParam<Kernel> {};

TEST_P(TranslatingCapsule, FluidMovesWithShellNodesCreatedAtFrontDestroyedAtBack) {
  const OneThread one_thread;
  // R ≈ 10 class cavity: inner radius 8, LSM layer to 8 + D + 2 (the interface set of
  // build_solid_model), D = 4; a generic centre (creation spread over the period, not in bursts).
  const double D = 4.0, v = 0.06;
  const int steps = 100;  // travel L = v × steps = 6 whole nodes
  const Eigen::Vector3d centre(14.3, 15.6, 15.2), v0(v, 0.0, 0.0);
  const auto offsets = shell_offsets(8.0, 8.0 + D + 2.0);
  const Grid grid(44, 31, 31);  // x: 14.3 − 14 … 20.3 + 14 inside [1, 42]
  auto lattice = make_lattice(GetParam(), grid, 1.0, RelaxationParameters{-1.3, -0.8});
  Rigid r = translated(offsets, centre, v0, 0.0);
  ShellCoupling coupling(*lattice, r.x, D, centre, 0.6);
  coupling.initialize(r.x.data());
  for (Index n = 0; n < grid.size(); ++n)
    if (lattice->node_type(n) == NodeType::FLUID) lattice->set_equilibrium(n, 1.0, v0);
  const Index fluid0 = lattice->fluid_node_count();

  std::vector<double> forces(3 * offsets.size());
  std::vector<NodeType> before;
  std::set<std::pair<int, int>> columns;  // (y, z) of every x-column that ever held fluid
  Index created = 0, destroyed = 0, wrong_side = 0;
  double worst_f = 0, worst_u = 0, worst_force = 0;
  for (int s = 1; s <= steps; ++s) {
    before = lattice->node_types();
    for (Index n = 0; n < grid.size(); ++n)
      if (before[static_cast<std::size_t>(n)] == NodeType::FLUID) {
        const auto c = grid.coordinates(n);
        columns.insert({c[1], c[2]});
      }
    r = translated(offsets, centre, v0, s);
    const CouplingStepReport report = coupling.prepare_step(r.x.data(), r.v.data());
    created += report.created;
    destroyed += report.destroyed;
    // Created nodes ahead of the centre (the front wall moves away from them), destroyed
    // behind it (the back wall sweeps over them).
    const double cx = centre.x() + v * s;
    for (Index n = 0; n < grid.size(); ++n) {
      const bool was = before[static_cast<std::size_t>(n)] == NodeType::FLUID;
      const bool is = lattice->node_type(n) == NodeType::FLUID;
      const double x = grid.position(n).x();
      if ((is && !was && x < cx) || (was && !is && x > cx)) ++wrong_side;
    }
    worst_f = std::max(worst_f, deviation_from_uniform(*lattice, v0));  // created nodes included
    lattice->step();
    coupling.spread_forces(forces.data());
    worst_f = std::max(worst_f, deviation_from_uniform(*lattice, v0));
    const Eigen::Vector3d P = lattice->total_momentum();
    const double M = lattice->total_mass();
    worst_u = std::max(worst_u, (P / M - v0).norm() / v);
    Eigen::Vector3d total = Eigen::Vector3d::Zero();
    double scale = 0;
    for (std::size_t j = 0; j < offsets.size(); ++j) {
      const Eigen::Vector3d f(forces[3 * j], forces[3 * j + 1], forces[3 * j + 2]);
      total += f;
      scale += f.norm();
    }
    worst_force = std::max(worst_force, total.norm() / scale);
  }
  // Round-off: f is recomputed every step from ~19 terms of O(1) (collision, Eq. 12) and the
  // Eq. (13) average of identical velocities, a fixed point, so the error does not accumulate;
  // the mean velocity and the net force are sums over ~2000 fluid nodes / ~5000 LSM nodes.
  // Measured (reference / fast kernel): f 1.7e-15 / 4.1e-15, mean velocity 2.5e-14 of v, net
  // force 2.0e-14 / 2.6e-14 of Σ|F_node|; bounds 3e-14, 2.5e-13, 2.5e-13 (7-10x).
  EXPECT_LT(worst_f, 3e-14);
  EXPECT_LT(worst_u, 2.5e-13);
  EXPECT_LT(worst_force, 2.5e-13);
  EXPECT_EQ(wrong_side, 0);
  // Travel exactly L = 6 whole nodes (0.06 × 100 = 6 to round-off; the generic centre keeps
  // every coverage threshold away from the end phase): L nodes per column at each end.
  const Index L = 6;
  EXPECT_EQ(created, L * static_cast<Index>(columns.size()));
  EXPECT_EQ(destroyed, L * static_cast<Index>(columns.size()));
  EXPECT_EQ(lattice->fluid_node_count(), fluid0);
  std::printf("[ translate ] %zu columns, created %lld, destroyed %lld over L = 6; max deviation "
              "f %.2e, mean velocity %.2e, net force %.2e\n",
              columns.size(), static_cast<long long>(created), static_cast<long long>(destroyed),
              worst_f, worst_u, worst_force);
}

INSTANTIATE_TEST_SUITE_P(Kernels, TranslatingCapsule,
                         ::testing::Values(Kernel::Reference, Kernel::Fast),
                         [](const auto& info) { return test::kernel_label(info.param); });

}  // namespace
}  // namespace lbmlsm::fluid
