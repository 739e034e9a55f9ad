// What advance() hands out from its last sweep (LatticeSpringSolver::advance(elastic_energy,
// gathered r, gathered v); SpringNetwork::StepOutputs): the elastic energy of Eq. (8) from the
// bond lengths of the last force evaluation, and the final positions and velocities of a node
// subset (the coupling interface). Both must be bit for bit what the separate passes give (the
// observables and the exchanged arrays of a run do not change), must not change the dynamics,
// and must not depend on the thread count: for the plane sweep (uniform and scaled springs,
// runs of one bond and overlapping runs), the unfused reference kernel and a wall.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/solid/lattice_spring_solver.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "lbmlsm/solid/surface_correction.hpp"
#include "lbmlsm/solid/wall_force.hpp"
#include "solid_test_support.hpp"

namespace lbmlsm::solid {
namespace {

constexpr double kE = 67.5, kRho = 11.25;

// Every third node, and a few more at the start of each plane: sorted, with planes that hold
// none, one or many of them.
std::vector<std::int64_t> some_nodes(const SpringNetwork& net) {
  std::vector<std::int64_t> ids;
  for (std::size_t i = 0; i < net.node_count(); ++i) {
    bool plane_start = false;
    for (std::size_t q = 0; q < net.plane_count(); ++q) plane_start |= i == net.plane_begin(q);
    if (i % 3 == 0 || plane_start) ids.push_back(static_cast<std::int64_t>(i));
  }
  return ids;
}

std::vector<double> gathered(const NodeArrays& a, const std::vector<std::int64_t>& ids) {
  std::vector<double> out;
  for (const auto id : ids) {
    const auto i = static_cast<std::size_t>(id);
    out.insert(out.end(), {a.x[i], a.y[i], a.z[i]});
  }
  return out;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](double x, double y) {
           return std::memcmp(&x, &y, sizeof x) == 0;
         });
}

bool same_bits(const NodeArrays& a, const NodeArrays& b) {
  return same_bits(a.x, b.x) && same_bits(a.y, b.y) && same_bits(a.z, b.z);
}

// Two copies of `solver` (a moving, strained state with external forces), one advanced with the
// outputs, one without: identical states, and the outputs equal to the separate passes.
void expect_outputs_match(const LatticeSpringSolver& start, const std::string& what,
                          int coupling_steps = 4) {
  SCOPED_TRACE(what);
  LatticeSpringSolver plain = start, fused = start;
  const std::vector<std::int64_t> ids = some_nodes(start.network());
  fused.set_gathered_nodes(ids);
  std::vector<double> gx(3 * ids.size()), gv(3 * ids.size());
  for (int step = 0; step < coupling_steps; ++step) {
    plain.advance();
    const bool energy = step % 2 == 0;  // also: a step without, then one with
    fused.advance(energy, gx.data(), gv.data());
    ASSERT_TRUE(same_bits(plain.positions(), fused.positions())) << "step " << step;
    ASSERT_TRUE(same_bits(plain.velocities(), fused.velocities())) << "step " << step;
    EXPECT_TRUE(same_bits(gx, gathered(plain.positions(), ids))) << "step " << step;
    EXPECT_TRUE(same_bits(gv, gathered(plain.velocities(), ids))) << "step " << step;
    const double e_pass = plain.elastic_energy(), e_fused = fused.elastic_energy();
    EXPECT_EQ(std::memcmp(&e_pass, &e_fused, sizeof e_pass), 0)
        << "step " << step << ": " << e_pass << " vs " << e_fused;
    EXPECT_GT(e_pass, 0.0);
    const SolidObservables a = plain.observables(Eigen::Vector3d::Zero());
    const SolidObservables b = fused.observables(Eigen::Vector3d::Zero());
    EXPECT_EQ(std::memcmp(&a.elastic_energy, &b.elastic_energy, sizeof(double)), 0);
    EXPECT_EQ(std::memcmp(&a.kinetic_energy, &b.kinetic_energy, sizeof(double)), 0);
    EXPECT_EQ(std::memcmp(&a.mean_radial_displacement, &b.mean_radial_displacement,
                          sizeof(double)),
              0);
    EXPECT_EQ(a.center_of_mass, b.center_of_mass);
    EXPECT_EQ(a.mean_velocity, b.mean_velocity);
    EXPECT_EQ(a.wall_force, b.wall_force);
    EXPECT_EQ(a.wall_energy, b.wall_energy);
    // a(t), no longer stored by the sweep, computed on demand with the kicks' expression.
    const NodeArrays& acc = fused.accelerations();
    const NodeArrays& f = fused.spring_forces();
    const NodeArrays& e = fused.external_forces();
    const double inv_m = 1.0 / fused.network().node_mass();
    const std::vector<double>& w = fused.wall_forces();
    bool same = true;
    for (std::size_t i = 0; i < acc.size(); ++i) {
      const double ax = w.empty() ? (f.x[i] + e.x[i]) * inv_m : (f.x[i] + e.x[i] + w[i]) * inv_m;
      const double ay = (f.y[i] + e.y[i]) * inv_m, az = (f.z[i] + e.z[i]) * inv_m;
      same = same && std::memcmp(&ax, &acc.x[i], sizeof ax) == 0 &&
             std::memcmp(&ay, &acc.y[i], sizeof ay) == 0 &&
             std::memcmp(&az, &acc.z[i], sizeof az) == 0;
    }
    EXPECT_TRUE(same) << "step " << step;
  }
  // Any other change of the state drops the kept energy (the pass is used again).
  NodeArrays x = test::perturbed(fused.positions(), 0.02, 5);
  fused.advance(true, gx.data(), gv.data());
  fused.set_state(x, fused.velocities());
  plain.set_state(x, plain.velocities());
  EXPECT_EQ(fused.elastic_energy(), plain.elastic_energy());
}

// A state that exercises every bond: perturbed positions, a rigid velocity, external forces.
LatticeSpringSolver moving(SpringNetwork net, int substeps) {
  LatticeSpringSolver s(std::move(net), substeps, 1.0);
  NodeArrays x = test::perturbed(s.network().reference_positions(), 0.05, 3);
  NodeArrays zero;
  zero.resize(s.positions().size());
  const NodeArrays v = test::perturbed(zero, 0.01, 4);
  s.set_state(x, v);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1e-3, 1e-3);
  NodeArrays& f = s.external_forces();
  for (std::size_t i = 0; i < f.size(); ++i) f.x[i] = u(rng), f.y[i] = u(rng), f.z[i] = u(rng);
  return s;
}

TEST(SolidStepOutputs, ShellOneAndThreeSubsteps) {
  // R = 12, h = 4: ~7 000 nodes, above SpringNetwork::kMinParallelNodes (the threaded sweep).
  const SpringNetwork net(spherical_shell_sites(12.0, 4.0), Eigen::Vector3d::Zero(), kE, kRho);
  ASSERT_TRUE(net.plane_sweep());
  ASSERT_GE(net.node_count(), SpringNetwork::kMinParallelNodes);
  expect_outputs_match(moving(net, 1), "shell, 1 substep");
  expect_outputs_match(moving(net, 3), "shell, 3 substeps");
}

TEST(SolidStepOutputs, ScaledSprings) {
  SpringNetwork net(spherical_shell_sites(12.0, 4.0), Eigen::Vector3d::Zero(), kE, kRho);
  net.set_stiffness_scales(membrane_stiffness_scales(net, Eigen::Vector3d::Zero()));
  expect_outputs_match(moving(net, 2), "membrane-corrected shell");
}

TEST(SolidStepOutputs, ShortAndOverlappingRunsAndTheReferenceKernel) {
  // Sorted by x but shuffled inside each plane: runs of one or a few bonds, overlapping runs
  // (as test_kernels.cpp); and the whole order shuffled: no plane sweep (reference kernel).
  std::vector<Eigen::Vector3i> sites = test::box_sites(5, 6, 7);
  std::mt19937 rng(11);
  for (int p = 0; p < 5; ++p) std::shuffle(sites.begin() + p * 42, sites.begin() + (p + 1) * 42, rng);
  const SpringNetwork planes(sites, Eigen::Vector3d::Zero(), kE, kRho);
  ASSERT_TRUE(planes.plane_sweep());
  expect_outputs_match(moving(planes, 2), "box shuffled in planes");
  std::shuffle(sites.begin(), sites.end(), rng);
  const SpringNetwork unsorted(sites, Eigen::Vector3d::Zero(), kE, kRho);
  ASSERT_FALSE(unsorted.plane_sweep());
  expect_outputs_match(moving(unsorted, 2), "box, unsorted (reference kernel)");
}

TEST(SolidStepOutputs, WithAWall) {
  // A shell moving into a hard wall that already acts on its first planes.
  const SpringNetwork net(spherical_shell_sites(10.0, 4.0), Eigen::Vector3d::Zero(), kE, kRho);
  LatticeSpringSolver s = moving(net, 3);
  s.set_uniform_velocity(Eigen::Vector3d(-0.01, 0, 0));
  s.set_wall(WallForce(WallForce::Kind::kHard, -12.6, 0.2, 1.0, -11.0), 5.4, false);
  expect_outputs_match(s, "shell at a hard wall", 6);
}

TEST(SolidStepOutputs, NodeEnergiesDoNotDependOnTheThreadCount) {
  const SpringNetwork net(spherical_shell_sites(12.0, 4.0), Eigen::Vector3d::Zero(), kE, kRho);
  const LatticeSpringSolver start = moving(net, 2);
  std::vector<double> energies, positions;
  const int threads = omp_get_max_threads();
  for (int t : {1, 2, 3}) {
    omp_set_num_threads(t);
    LatticeSpringSolver s = start;
    s.set_gathered_nodes(some_nodes(s.network()));
    std::vector<double> gx(3 * s.gathered_nodes().size()), gv(gx.size());
    s.advance(true, gx.data(), gv.data());
    const double e = s.elastic_energy();
    if (energies.empty()) {
      energies.push_back(e);
      positions = gx;
    } else {
      EXPECT_EQ(std::memcmp(&e, &energies[0], sizeof e), 0) << t << " threads";
      EXPECT_TRUE(same_bits(gx, positions)) << t << " threads";
    }
    // The observables' first sums come from the sweep except the blocks two threads share
    // (which move with the thread count): the separate pass's bits for any count.
    LatticeSpringSolver plain = start;
    plain.advance();
    const SolidObservables a = plain.observables(Eigen::Vector3d::Zero());
    const SolidObservables b = s.observables(Eigen::Vector3d::Zero());
    EXPECT_EQ(std::memcmp(&a.kinetic_energy, &b.kinetic_energy, sizeof(double)), 0) << t;
    EXPECT_EQ(std::memcmp(&a.elastic_energy, &b.elastic_energy, sizeof(double)), 0) << t;
    EXPECT_EQ(std::memcmp(&a.mean_radial_displacement, &b.mean_radial_displacement,
                          sizeof(double)),
              0)
        << t;
    EXPECT_EQ(a.center_of_mass, b.center_of_mass) << t;
    EXPECT_EQ(a.mean_velocity, b.mean_velocity) << t;
  }
  omp_set_num_threads(threads);
}

TEST(SolidStepOutputs, GatheredNodesMustIncrease) {
  const SpringNetwork net(spherical_shell_sites(6.0, 2.0), Eigen::Vector3d::Zero(), kE, kRho);
  LatticeSpringSolver s(net, 1, 1.0);
  EXPECT_THROW(s.set_gathered_nodes({3, 2}), Error);
  EXPECT_THROW(s.set_gathered_nodes({-1}), Error);
  EXPECT_THROW(s.set_gathered_nodes({static_cast<std::int64_t>(net.node_count())}), Error);
  EXPECT_NO_THROW(s.set_gathered_nodes({0, 5, 9}));
}

}  // namespace
}  // namespace lbmlsm::solid
