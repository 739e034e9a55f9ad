// ShellCoupling's per-step scan of the interface positions (paper Sec. II C: the √3/2 coverage
// test, node creation/destruction) and its list maintenance, checked against brute force:
// the coverage at the box faces (corners outside the box), the candidate lists (exactly the LSM
// nodes within D + skin/2 of each link midpoint at the build), non-finite input refused before
// any state changes, and the same results for 1, 2 and 3 threads.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "fluid_test_support.hpp"
#include "shell_test_support.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"

namespace lbmlsm::fluid {
namespace {

using test::Kernel;
using test::make_lattice;

const RelaxationParameters kRelax{-1.0, -1.0};


/// x = c + X (1 + ε), v = X ε̇ + u (packed 3n).
void breathe(const Eigen::Vector3d& c, const std::vector<Eigen::Vector3d>& offsets, double strain,
             double rate, const Eigen::Vector3d& u, std::vector<double>& x, std::vector<double>& v) {
  x.resize(3 * offsets.size());
  v.resize(3 * offsets.size());
  for (std::size_t j = 0; j < offsets.size(); ++j)
    for (int a = 0; a < 3; ++a) {
      x[3 * j + a] = c[a] + offsets[j][a] * (1.0 + strain);
      v[3 * j + a] = offsets[j][a] * rate + u[a];
    }
}

Eigen::Vector3d at(const std::vector<double>& packed, std::size_t j) {
  return Eigen::Vector3d(packed[3 * j], packed[3 * j + 1], packed[3 * j + 2]);
}

/// Lattice nodes whose SOLID state disagrees with "within √3/2 of an LSM node" (brute force).
Index coverage_mismatches(const FluidLattice& lattice, const std::vector<double>& x) {
  const Grid& g = lattice.grid();
  std::vector<std::uint8_t> covered(static_cast<std::size_t>(g.size()), 0);
  for (std::size_t j = 0; j < x.size() / 3; ++j) {
    const Eigen::Vector3d p = at(x, j) - g.origin();
    for (int dz = -1; dz <= 2; ++dz)
      for (int dy = -1; dy <= 2; ++dy)
        for (int dx = -1; dx <= 2; ++dx) {
          const int cx = static_cast<int>(std::floor(p.x())) + dx;
          const int cy = static_cast<int>(std::floor(p.y())) + dy;
          const int cz = static_cast<int>(std::floor(p.z())) + dz;
          if (cx < 0 || cx >= g.nx() || cy < 0 || cy >= g.ny() || cz < 0 || cz >= g.nz()) continue;
          const Eigen::Vector3d d = p - Eigen::Vector3d(cx, cy, cz);
          if (d.x() * d.x() + d.y() * d.y() + d.z() * d.z() <= 0.75)
            covered[static_cast<std::size_t>(g.index(cx, cy, cz))] = 1;
        }
  }
  Index wrong = 0;
  for (Index n = 0; n < g.size(); ++n)
    if ((covered[static_cast<std::size_t>(n)] != 0) != (lattice.node_type(n) == NodeType::SOLID))
      ++wrong;
  return wrong;
}

TEST(ClassificationScan, CoverageAtTheBoxFacesMatchesBruteForce) {
  // The shell's outer layers stick out of the box through the low x face and the high y face
  // (LSM nodes with no corner in the box, or one layer of corners), while the fluid inside the
  // inner radius stays off the faces. Breathing and drifting, nodes are created and destroyed.
  const Grid grid(26, 27, 30, Eigen::Vector3d(-3.0, 2.0, 0.5));
  auto lattice = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
  const Eigen::Vector3d c(-3.0 + 10.6, 2.0 + 16.3, 0.5 + 14.8);  // 10.6 from x = low, 10.7 to y = high
  const auto offsets = test::shell_offsets(7.0, 13.0);
  std::vector<double> x, v;
  breathe(c, offsets, 0.0, 0.0, Eigen::Vector3d::Zero(), x, v);
  Index outside = 0;  // LSM nodes with no lattice corner in the box along x or y
  for (std::size_t j = 0; j < offsets.size(); ++j) {
    const Eigen::Vector3d p = at(x, j) - grid.origin();
    if (std::floor(p.x()) < -1 || std::floor(p.y()) > grid.ny()) ++outside;
  }
  EXPECT_GT(outside, 50);
  ShellCoupling coupling(*lattice, x, 3.0, c);
  coupling.initialize(x.data());
  EXPECT_EQ(coverage_mismatches(*lattice, x), 0);
  Index created = 0, destroyed = 0;
  for (int s = 1; s <= 8; ++s) {
    const double w = 2 * M_PI / 8.0, e = 0.04 * std::sin(w * s);
    const Eigen::Vector3d drift(0.05 * s, -0.03 * s, 0.02 * s);
    breathe(c + drift, offsets, e, 0.04 * w * std::cos(w * s), Eigen::Vector3d(0.05, -0.03, 0.02), x, v);
    const CouplingStepReport r = coupling.prepare_step(x.data(), v.data());
    created += r.created;
    destroyed += r.destroyed;
    EXPECT_EQ(coverage_mismatches(*lattice, x), 0) << "step " << s;
  }
  EXPECT_GT(created, 0);
  EXPECT_GT(destroyed, 0);
}

/// (link, LSM node) pairs within `radius` of the link midpoints, LSM nodes at `built`.
std::int64_t brute_candidate_pairs(const FluidLattice& lattice, const std::vector<double>& built,
                                   double radius) {
  std::int64_t pairs = 0;
  for (const BoundaryLink& link : lattice.boundary_links())
    for (std::size_t j = 0; j < built.size() / 3; ++j) {
      const Eigen::Vector3d d = at(built, j) - link.midpoint;
      if (d.x() * d.x() + d.y() * d.y() + d.z() * d.z() <= radius * radius) ++pairs;
    }
  return pairs;
}

TEST(ClassificationScan, ListsHoldExactlyTheNodesWithinTheSearchRadius) {
  // The Verlet lists (built with the cell list and the candidates' ordering) hold exactly the
  // LSM nodes within D + skin/2 of each midpoint at the build positions: after the build, and
  // after steps that added lists for new links only.
  const Grid grid(32, 32, 32);
  auto lattice = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
  const double D = 3.0, skin = 1.0;
  const Eigen::Vector3d c(15.6, 16.2, 15.9);
  const auto offsets = test::shell_offsets(9.0, 9.0 + D + 2.0);
  std::vector<double> x, v, built;
  breathe(c, offsets, 0.0, 0.0, Eigen::Vector3d::Zero(), x, v);
  ShellCoupling coupling(*lattice, x, D, c, skin);
  coupling.initialize(x.data());
  built = x;
  EXPECT_EQ(coupling.candidate_pairs(), brute_candidate_pairs(*lattice, built, D + 0.5 * skin));
  Index new_links = 0;
  for (int s = 1; s <= 6; ++s) {
    breathe(c, offsets, 0.005 * s, 0.005, Eigen::Vector3d::Zero(), x, v);  // ≤ 0.42 at r = 14
    const CouplingStepReport r = coupling.prepare_step(x.data(), v.data());
    ASSERT_FALSE(r.neighbour_lists_rebuilt) << "step " << s;
    new_links += r.new_links;
    EXPECT_EQ(coupling.candidate_pairs(), brute_candidate_pairs(*lattice, built, D + 0.5 * skin))
        << "step " << s;
  }
  EXPECT_GT(new_links, 100);
}

TEST(ClassificationScan, NonFiniteInputIsRefusedBeforeAnyStateChanges) {
  const Grid grid(30, 30, 30);
  const double D = 3.0;
  const Eigen::Vector3d c(14.6, 15.2, 14.9);
  const auto offsets = test::shell_offsets(8.0, 8.0 + D + 2.0);
  std::vector<double> x0, v0, x, v;
  breathe(c, offsets, 0.0, 0.0, Eigen::Vector3d::Zero(), x0, v0);
  auto lattice = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
  auto fresh = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
  ShellCoupling coupling(*lattice, x0, D, c), untouched(*fresh, x0, D, c);
  coupling.initialize(x0.data());
  untouched.initialize(x0.data());
  // A step that creates and destroys nodes, with one bad value each time.
  breathe(c + Eigen::Vector3d(0.4, 0.0, 0.0), offsets, 0.0, 0.0, Eigen::Vector3d(0.4, 0, 0), x, v);
  for (const double bad : {std::numeric_limits<double>::quiet_NaN(),
                           std::numeric_limits<double>::infinity()}) {
    std::vector<double> xb = x, vb = v;
    xb[3 * 1000 + 1] = bad;
    try {
      coupling.prepare_step(xb.data(), v.data());
      ADD_FAILURE() << "a non-finite position was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("1 interface nodes have non-finite positions"),
                std::string::npos)
          << e.what();
    }
    vb[3 * 77 + 2] = -bad;
    try {
      coupling.prepare_step(x.data(), vb.data());
      ADD_FAILURE() << "a non-finite velocity was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("1 interface nodes have non-finite velocities"),
                std::string::npos)
          << e.what();
    }
  }
  // Nothing changed: the same step gives what it gives on a coupling that never saw bad input.
  const CouplingStepReport a = coupling.prepare_step(x.data(), v.data());
  const CouplingStepReport b = untouched.prepare_step(x.data(), v.data());
  EXPECT_GT(a.created + a.destroyed, 0);
  EXPECT_EQ(a.created, b.created);
  EXPECT_EQ(a.destroyed, b.destroyed);
  EXPECT_EQ(lattice->node_types(), fresh->node_types());
  EXPECT_EQ(coverage_mismatches(*lattice, x), 0);
  const auto& la = lattice->boundary_links();
  const auto& lb = fresh->boundary_links();
  ASSERT_EQ(la.size(), lb.size());
  for (std::size_t l = 0; l < la.size(); ++l) ASSERT_EQ(la[l].wall_velocity, lb[l].wall_velocity);
}

TEST(ClassificationScan, SameTypesListsAndWallVelocitiesForAnyThreadCount) {
  // > 4096 LSM nodes, so the scan runs on all threads; a breathing, drifting shell.
  const Grid grid(34, 34, 34);
  const double D = 3.0;
  const Eigen::Vector3d c(16.6, 17.2, 16.9);
  const auto offsets = test::shell_offsets(9.0, 9.0 + D + 2.0);
  ASSERT_GT(offsets.size(), 4096u);
  struct Run {
    std::vector<std::vector<NodeType>> types;
    std::vector<std::vector<double>> velocities;
    std::vector<std::int64_t> pairs, blocks;
  };
  const auto run = [&](int threads) {
    omp_set_num_threads(threads);
    Run out;
    auto lattice = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
    std::vector<double> x, v;
    breathe(c, offsets, 0.0, 0.0, Eigen::Vector3d::Zero(), x, v);
    ShellCoupling coupling(*lattice, x, D, c);
    coupling.initialize(x.data());
    for (int s = 1; s <= 8; ++s) {
      const double w = 2 * M_PI / 6.0;
      breathe(c + Eigen::Vector3d(0.07 * s, 0.0, -0.05 * s), offsets, 0.03 * std::sin(w * s),
              0.03 * w * std::cos(w * s), Eigen::Vector3d(0.07, 0.0, -0.05), x, v);
      coupling.prepare_step(x.data(), v.data());
      out.types.push_back(lattice->node_types());
      std::vector<double> u;
      for (const BoundaryLink& l : lattice->boundary_links())
        u.insert(u.end(), {l.wall_velocity.x(), l.wall_velocity.y(), l.wall_velocity.z()});
      out.velocities.push_back(u);
      out.pairs.push_back(coupling.candidate_pairs());
      out.blocks.push_back(coupling.candidate_blocks());
    }
    return out;
  };
  const int max_threads = omp_get_max_threads();
  const Run one = run(1);
  for (const int threads : {2, 3}) {
    const Run other = run(threads);
    for (std::size_t s = 0; s < one.types.size(); ++s) {
      EXPECT_EQ(one.types[s], other.types[s]) << threads << " threads, step " << s + 1;
      EXPECT_EQ(one.pairs[s], other.pairs[s]);
      EXPECT_EQ(one.blocks[s], other.blocks[s]);
      ASSERT_EQ(one.velocities[s].size(), other.velocities[s].size());
      EXPECT_EQ(std::memcmp(one.velocities[s].data(), other.velocities[s].data(),
                            one.velocities[s].size() * sizeof(double)),
                0)
          << threads << " threads, step " << s + 1;
    }
  }
  omp_set_num_threads(max_threads);
}

}  // namespace
}  // namespace lbmlsm::fluid
