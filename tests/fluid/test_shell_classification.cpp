// ShellCoupling classification (paper Sec. II C, Fig. 1): SOLID = the LBM nodes within √3/2 of
// an LSM node, a leaking shell refused; as the shell moves, the creation of fluid nodes (density of
// the neighbours, f_eq at the Eq. 13 velocity) and their destruction, layer by layer.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "fluid_test_support.hpp"
#include "lbmlsm/fluid/collision.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"
#include "shell_test_support.hpp"

namespace lbmlsm::fluid {
namespace {

// The shell set-up (shell_test_support.hpp) and the lattice helpers (fluid_test_support.hpp).
using namespace test;

// ---- classification --------------------------------------------------------------------------

TEST(ShellCoupling, ClassifiesStaticShellAndRefusesLeaks) {
  const Grid grid(30, 30, 30);
  auto lattice = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
  const Eigen::Vector3d c(14.7, 15.2, 14.9);
  const auto offsets = shell_offsets(10.0, 13.0);
  std::vector<double> x, v;
  apply(Motion{c}, offsets, x, v);
  ShellCoupling coupling(*lattice, x, 3.0, c);
  coupling.initialize(x.data());
  EXPECT_EQ(coupling.interface_node_count(), static_cast<Index>(offsets.size()));
  expect_classification(*lattice, x);
  // Fluid = the non-solid nodes inside the inner radius; inactive = the ones outside.
  Index fluid = 0, misplaced = 0;
  for (Index n = 0; n < grid.size(); ++n) {
    const double r = (grid.position(n) - c).norm();
    const NodeType t = lattice->node_type(n);
    if (t == NodeType::FLUID) ++fluid;
    if (t == NodeType::FLUID && r >= 10.0) ++misplaced;
    if (t == NodeType::INACTIVE && r <= 13.0 - 1.0) ++misplaced;
    if (t != NodeType::SOLID && r < 10.0 && t != NodeType::FLUID) ++misplaced;
  }
  EXPECT_EQ(misplaced, 0);
  EXPECT_EQ(fluid, lattice->fluid_node_count());
  EXPECT_GT(fluid, 3000);  // ~ (4π/3)·9.3³
  std::printf("[ classification ] fluid %lld, solid/inactive by brute force: 0 mismatches "
              "asserted\n", static_cast<long long>(fluid));
  EXPECT_TRUE(coupling.unmapped_links().empty());

  // The √3/2 radius itself (Sec. II C): the brute-force check above can only see an error in the
  // radius if some LBM–LSM distance lies near it. With the centre's fractional part (0.7, 0.2,
  // 0.88) the nearest squared distances include 0.3² + 0.8² + 0.12² = 0.7444 (inside), with
  // (0.7, 0.2, 0.85) 0.3² + 0.8² + 0.15² = 0.7525 (outside): a 1 % error in (√3/2)² either way
  // (0.7425 or 0.7575) misclassifies nodes of one of them (the mutation check's cover_radius).
  for (const double cz : {14.88, 14.85}) {
    const Eigen::Vector3d c2(14.7, 15.2, cz);
    std::vector<double> x2, v2;
    apply(Motion{c2}, offsets, x2, v2);
    auto lattice3 = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
    ShellCoupling near_radius(*lattice3, x2, 3.0, c2);
    near_radius.initialize(x2.data());
    expect_classification(*lattice3, x2);
    Index probes = 0;  // nodes within 1 % of the radius (in d²) on the side this centre tests
    for (Index n = 0; n < grid.size(); ++n) {
      const double d2 = min_distance2(grid.position(n), x2);
      if (cz == 14.88 ? (d2 > 0.7425 && d2 <= 0.75) : (d2 > 0.75 && d2 < 0.7575)) ++probes;
    }
    EXPECT_GT(probes, 0) << "no LBM-LSM distance within 1 % of the radius at centre z " << cz;
  }

  // A hole (LSM nodes removed in a cylinder of radius 1.5 along +x) lets the fluid reach the box.
  std::vector<Eigen::Vector3d> leaky;
  for (const auto& X : offsets)
    if (!(X.x() > 0 && X.y() * X.y() + X.z() * X.z() < 1.5 * 1.5)) leaky.push_back(X);
  apply(Motion{c}, leaky, x, v);
  auto lattice2 = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
  ShellCoupling leaking(*lattice2, x, 3.0, c);
  try {
    leaking.initialize(x.data());
    ADD_FAILURE() << "a leaking shell was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("reaches the box face"), std::string::npos) << e.what();
  }
  // Interior point in the solid (empty region) and outside the box.
  apply(Motion{c}, offsets, x, v);
  ShellCoupling in_solid(*lattice2, x, 3.0, c + Eigen::Vector3d(11.0, 0, 0));
  EXPECT_THROW(in_solid.initialize(x.data()), Error);
  ShellCoupling outside(*lattice2, x, 3.0, Eigen::Vector3d(-5, 0, 0));
  EXPECT_THROW(outside.initialize(x.data()), Error);
}

// ---- creation and destruction ----------------------------------------------------------------

TEST(ShellCoupling, CreatedNodesGetNeighbourDensityAndWallVelocityDestroyedAreReported) {
  const Grid grid(34, 34, 34);
  auto lattice = make_lattice(Kernel::Reference, grid, 1.0, kRelax);
  const double D = 3.0;
  Motion m{Eigen::Vector3d(16.6, 17.2, 16.9)};
  const auto offsets = shell_offsets(9.0, 9.0 + D + 2.0);
  std::vector<double> x, v;
  apply(m, offsets, x, v);
  ShellCoupling coupling(*lattice, x, D, m.centre);
  coupling.initialize(x.data());
  test::randomise(*lattice, 23);

  // 2.3: at least two lattice nodes freed in a row along x in one step (a chain of freed nodes,
  // created in two layers).
  for (const double dx : {0.45, 2.3}) {
    std::vector<NodeType> before = lattice->node_types();
    std::vector<double> rho(static_cast<std::size_t>(grid.size()), 0.0);
    std::vector<Eigen::Vector3d> j(static_cast<std::size_t>(grid.size()), Eigen::Vector3d::Zero());
    for (Index n = 0; n < grid.size(); ++n) {
      if (lattice->node_type(n) != NodeType::FLUID) continue;
      rho[static_cast<std::size_t>(n)] = lattice->density(n);
      j[static_cast<std::size_t>(n)] = lattice->momentum(n);
    }
    m.shift.x() += dx;
    m.velocity = Eigen::Vector3d(0.02, 0.01, -0.01);
    m.omega = Eigen::Vector3d(0.001, 0.002, -0.003);
    apply(m, offsets, x, v);
    const CouplingStepReport r = coupling.prepare_step(x.data(), v.data());
    expect_classification(*lattice, x);

    // Layers of creation, reconstructed from the node types before and after the step (the rule
    // of Sec. II C as prepare_step() applies it): layer 1 = freed nodes with a fluid neighbour
    // that survived the step; layer m = the remaining freed nodes with a neighbour in a layer
    // < m. A layer's densities are taken before any of its nodes is converted, so a node of
    // layer m gets the mean density of its neighbours that were fluid then: the surviving old
    // fluid nodes (layer 0) and the nodes of layers 1 … m−1. For a node without an old fluid
    // neighbour (m ≥ 2) that is the mean over earlier created nodes only.
    constexpr int kNotFluid = std::numeric_limits<int>::max();
    std::vector<int> layer(static_cast<std::size_t>(grid.size()), kNotFluid);
    for (Index n = 0; n < grid.size(); ++n) {
      const auto u = static_cast<std::size_t>(n);
      if (before[u] == NodeType::FLUID && lattice->node_type(n) == NodeType::FLUID) layer[u] = 0;
    }
    int layers = 0;
    for (bool grew = true; grew;) {
      grew = false;
      const int next = layers + 1;
      for (Index n = 0; n < grid.size(); ++n) {
        const auto u = static_cast<std::size_t>(n);
        if (!(before[u] == NodeType::SOLID && lattice->node_type(n) == NodeType::FLUID) ||
            layer[u] != kNotFluid)
          continue;
        for (int i = 1; i < D3Q19::Q; ++i) {
          if (layer[static_cast<std::size_t>(grid.neighbour(n, i))] < next) {
            layer[u] = next;  // (< next: nodes assigned in this sweep do not count)
            grew = true;
            break;
          }
        }
      }
      if (grew) layers = next;
    }
    EXPECT_EQ(r.creation_layers, layers);

    // Destroyed: FLUID → SOLID, reported exactly (same ascending order of summation).
    MassMomentum destroyed;
    Index n_destroyed = 0, n_created = 0, n_inactivated = 0, n_second_layer = 0;
    MassMomentum created;
    double worst_density[2] = {0.0, 0.0};  // first layer, later layers
    for (Index n = 0; n < grid.size(); ++n) {
      const auto u = static_cast<std::size_t>(n);
      const NodeType now = lattice->node_type(n);
      if (before[u] == NodeType::FLUID && now == NodeType::SOLID) {
        ++n_destroyed;
        destroyed.mass += rho[u];
        destroyed.momentum += j[u];
      }
      if (before[u] == NodeType::SOLID && now == NodeType::INACTIVE) {
        ++n_inactivated;
        for (int i = 1; i < D3Q19::Q; ++i)
          EXPECT_NE(lattice->node_type(grid.neighbour(n, i)), NodeType::FLUID);
      }
      if (before[u] == NodeType::SOLID && now == NodeType::FLUID) {
        ++n_created;
        ASSERT_NE(layer[u], kNotFluid) << "a created node outside every creation layer";
        // Expected density: the mean over the neighbours fluid when its layer was created; the
        // densities of old nodes are those recorded before the step, of created nodes the
        // ρ = Σ f_i they were given (no step has run since).
        double sum = 0;
        int count = 0;
        for (int i = 1; i < D3Q19::Q; ++i) {
          const Index nb = grid.neighbour(n, i);
          const auto w = static_cast<std::size_t>(nb);
          if (layer[w] < layer[u]) {
            sum += layer[w] == 0 ? rho[w] : lattice->density(nb);
            ++count;
          }
        }
        ASSERT_GT(count, 0);
        if (layer[u] >= 2) ++n_second_layer;
        bool found = false;
        const Eigen::Vector3d vw = brute_eq13(grid.position(n), x, v, D, nullptr, &found);
        ASSERT_TRUE(found);
        std::array<double, D3Q19::Q> f{};
        lattice->get_distributions(n, f.data());
        const Moments mo = moments(f.data());
        const double err = std::abs(mo.density - sum / count);
        double& worst = worst_density[layer[u] >= 2 ? 1 : 0];
        worst = std::max(worst, err);
        EXPECT_LT(err, 2e-15) << "layer " << layer[u];  // see below
        EXPECT_LT((mo.momentum / mo.density - vw).norm(), 1e-15);  // Eq. (3) at v_wall
        // The node is at equilibrium: Π = ρ c_f² I + ρ v v (Eq. 4).
        const Eigen::Matrix3d pi = mo.density * D3Q19::cs2 * Eigen::Matrix3d::Identity() +
                                   mo.momentum * mo.momentum.transpose() / mo.density;
        EXPECT_LT((mo.momentum_flux - pi).cwiseAbs().maxCoeff(), 1e-15);
        created.mass += mo.density;
        created.momentum += mo.momentum;
      }
    }
    // ρ ≈ 1: the mean and Σ f_i of the new node's f_eq differ by round-off only (measured
    // max |error| ≤ 5.6e-16 = 2.5 ulp in both kinds of layer, printed below); bound 2e-15.
    // The densities are random (±5 % and ±10 % per f_i), so ρ_0 = 1 would miss by ~1e-2, as
    // would a 1 % error in the created density.
    std::printf("[ creation ] shift %.2f: max |rho - mean of the neighbours fluid at creation| = "
                "%.2e (first layer), %.2e (later layers)\n",
                dx, worst_density[0], worst_density[1]);
    EXPECT_EQ(r.destroyed, n_destroyed);
    EXPECT_EQ(r.created, n_created);
    EXPECT_EQ(r.inactivated, n_inactivated);
    EXPECT_GT(n_destroyed, 50);
    EXPECT_GT(n_created, 50);
    EXPECT_GT(n_inactivated, 50);  // outer surface: freed nodes with no fluid beside them
    EXPECT_GT(r.solidified, 50);   // outer surface: vacuum covered by the moving shell
    EXPECT_EQ(r.destroyed_total.mass, destroyed.mass);
    EXPECT_EQ(r.destroyed_total.momentum, destroyed.momentum);
    // Exact up to the re-summation of the f_i in moments().
    EXPECT_NEAR(r.created_total.mass, created.mass, 1e-14 * created.mass);
    EXPECT_LT((r.created_total.momentum - created.momentum).norm(), 1e-14);
    if (dx > 1.0) {
      EXPECT_GT(n_second_layer, 0) << "the chain case did not occur";
      EXPECT_GE(r.creation_layers, 2);
    }
    std::printf("[ creation ] shift %.2f: created %lld in %d layers (%lld without an old fluid "
                "neighbour), destroyed %lld, inactivated %lld, solidified %lld\n",
                dx, static_cast<long long>(n_created), r.creation_layers, static_cast<long long>(n_second_layer), static_cast<long long>(n_destroyed), static_cast<long long>(n_inactivated),
                static_cast<long long>(r.solidified));
    lattice->step();
  }
}

}  // namespace
}  // namespace lbmlsm::fluid
