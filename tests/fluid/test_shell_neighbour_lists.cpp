// ShellCoupling Verlet lists (paper Sec. II C; docs/performance.md): the (link, LSM node) lists
// reused until a node has moved more than skin/2 give the same wall velocities and forces, bit
// for bit, as lists rebuilt every step.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "fluid_test_support.hpp"
#include "shell_test_support.hpp"

namespace lbmlsm::fluid {
namespace {

// The shell set-up of shell_test_support.hpp.
using namespace test;

TEST(ShellCoupling, VerletReuseIsBitIdenticalToRebuildingEveryStep) {
  const int steps = 10;
  const ShellRun reuse = run_shell(2, false, steps);
  const ShellRun fresh = run_shell(2, true, steps);
  expect_bit_identical(reuse, fresh, "reused and rebuilt lists");
  ASSERT_EQ(fresh.reports.size(), static_cast<std::size_t>(steps));
  for (const CouplingStepReport& report : fresh.reports) EXPECT_TRUE(report.neighbour_lists_rebuilt);
  // The reusing run rebuilt exactly when a node had moved more than skin/2 = 0.5 since the last
  // build: replay the displacement of the fastest node.
  const std::vector<Eigen::Vector3d> offsets = shell_offsets(10.0, 17.0);
  Motion m{Eigen::Vector3d(19.6, 20.3, 19.8)};
  std::vector<double> x, v, built;
  apply(m, offsets, built, v);
  int rebuilds = 0, reused_with_new_links = 0;
  for (int s = 0; s < steps; ++s) {
    const double t = s + 1.0;
    m.strain = 0.012 * std::sin(0.7 * t);
    m.shift = Eigen::Vector3d(0.09 * t, -0.04 * t, 0.02 * t);
    apply(m, offsets, x, v);
    double max_d = 0;
    for (std::size_t j = 0; j < offsets.size(); ++j)
      max_d = std::max(max_d, (at(x, j) - at(built, j)).norm());
    const CouplingStepReport& rep = reuse.reports[static_cast<std::size_t>(s)];
    std::printf("[ verlet ] step %d: max displacement %.3f, rebuilt %d, new links %lld of %lld\n",
                s, max_d, int(rep.neighbour_lists_rebuilt), static_cast<long long>(rep.new_links),
                static_cast<long long>(rep.boundary_links));
    // Rebuilt iff a node moved more than skin/2 = 0.5 since the last build.
    EXPECT_EQ(rep.neighbour_lists_rebuilt, max_d > 0.5)
        << "step " << s << ", max displacement " << max_d;
    if (rep.neighbour_lists_rebuilt) {
      built = x;
      ++rebuilds;
    } else if (rep.new_links > 0) {
      ++reused_with_new_links;
    }
  }
  EXPECT_GE(rebuilds, 1);
  EXPECT_LE(rebuilds, 4);
  EXPECT_GE(reused_with_new_links, 3);  // the incremental path (lists for new links only) ran
}


// A shell whose +x cap is pushed in (a dent growing by 0.12 Δx per step at the pole) while the
// rest stays put, as the impact's flattened side rests on the wall while parts of the shell
// still move: the partial refresh re-bases only the cap's nodes and gives new lists only to the
// links near them (shell_coupling_refresh.cpp). Returns every step's wall velocities and node
// forces; `rebuild_every_step` gives the reference.
struct DentRun {
  ShellRun run;
  std::int64_t refreshes = 0, rebuilds = 0, rebased = 0;
};

DentRun run_dent(int threads, bool rebuild_every_step, MappingPath path, int steps, double speed) {
  const int saved = omp_get_max_threads();
  omp_set_num_threads(threads);
  const Grid grid(40, 40, 40);
  auto lattice = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
  const double D = 5.0;
  const Eigen::Vector3d centre(19.6, 20.3, 19.8);
  const auto offsets = shell_offsets(10.0, 10.0 + D + 2.0);
  const auto motion = [&](double t, std::vector<double>& x, std::vector<double>& v) {
    x.resize(3 * offsets.size());
    v.resize(3 * offsets.size());
    for (std::size_t j = 0; j < offsets.size(); ++j) {
      const Eigen::Vector3d& X = offsets[j];
      const double c = X.x() / X.norm();  // 0 … 1 over the cap within 26° of +x
      const double share = c > 0.9 ? (c - 0.9) / 0.1 : 0.0;
      const Eigen::Vector3d p = centre + X + Eigen::Vector3d(-speed * t * share, 0.0, 0.0);
      const Eigen::Vector3d u(-speed * share, 0.0, 0.0);
      for (int c = 0; c < 3; ++c) {
        x[3 * j + static_cast<std::size_t>(c)] = p[c];
        v[3 * j + static_cast<std::size_t>(c)] = u[c];
      }
    }
  };
  std::vector<double> x, v, f(3 * offsets.size());
  motion(0.0, x, v);
  ShellCoupling coupling(*lattice, x, D, centre);
  coupling.set_mapping(path);
  coupling.set_rebuild_every_step(rebuild_every_step);
  // The cap's reach (D + skin/2 + √2/2, marked by coarse cells) covers much of this small
  // shell's inside: allow refreshes of any share of the links (the default 0.3 rebuilds here).
  coupling.set_refresh_limit(1.0);
  coupling.initialize(x.data());
  test::randomise(*lattice, 23);
  DentRun dent;
  for (int s = 0; s < steps; ++s) {
    motion(s + 1.0, x, v);
    const CouplingStepReport report = coupling.prepare_step(x.data(), v.data());
    dent.run.reports.push_back(report);
    dent.rebased += report.rebased_nodes;
    lattice->step();
    coupling.spread_forces(f.data());
    std::vector<Eigen::Vector3d> vb;
    for (const BoundaryLink& l : lattice->boundary_links()) vb.push_back(l.wall_velocity);
    dent.run.wall_velocities.push_back(vb);
    dent.run.forces.push_back(f);
  }
  dent.refreshes = coupling.list_refreshes();
  dent.rebuilds = coupling.list_rebuilds();
  omp_set_num_threads(saved);
  return dent;
}

TEST(ShellCoupling, PartialRefreshIsBitIdenticalToRebuildingEveryStep) {
  // Against lists rebuilt from scratch at every step, on 1, 2 and 3 threads, both vector paths:
  // the same wall velocities (Eq. 13) and node forces (Eq. 16), bit for bit, while the refresh
  // ran (a node within D missing from a list would change Σ 1/d² and both).
  const int steps = 16;
  // Two speeds of the dent: at 0.09 Δx per step a refresh falls on a step that also destroys
  // fluid nodes (new links and refreshed lists in one update).
  for (const MappingPath path : {MappingPath::PerNode, MappingPath::Fast}) {
    for (const int threads : {1, 2, 3}) {
      int refreshed_with_new_links = 0;
      for (const double speed : {0.12, 0.09}) {
        const DentRun fresh = run_dent(1, true, path, steps, speed);
        const DentRun dent = run_dent(threads, false, path, steps, speed);
        std::printf("[ refresh ] path %d, %d threads: %lld refreshes (%lld nodes re-based), %lld "
                    "rebuilds (initialize's included)\n",
                    static_cast<int>(path), threads, static_cast<long long>(dent.refreshes),
                    static_cast<long long>(dent.rebased), static_cast<long long>(dent.rebuilds));
        EXPECT_GE(dent.refreshes, 2) << threads << " threads";
        EXPECT_EQ(dent.rebuilds, 1) << "only initialize() rebuilt, " << threads << " threads";
        expect_bit_identical(dent.run, fresh.run, "refreshed and rebuilt lists");
        for (const CouplingStepReport& r : dent.run.reports) {
          EXPECT_FALSE(r.neighbour_lists_rebuilt);
          if (r.neighbour_lists_refreshed) {
            EXPECT_GT(r.rebased_nodes, 0);
            // At most half the nodes (3n force components): else a full rebuild.
            EXPECT_LE(r.rebased_nodes, static_cast<Index>(fresh.run.forces[0].size() / 6));
            EXPECT_GT(r.new_links, 0);
            EXPECT_LT(r.new_links, r.boundary_links);
            refreshed_with_new_links += r.created + r.destroyed > 0 ? 1 : 0;
          }
        }
      }
      std::printf("[ refresh ] %d refreshes on steps that also changed the links\n",
                  refreshed_with_new_links);
      EXPECT_GE(refreshed_with_new_links, 1) << threads << " threads";
    }
  }
}

}  // namespace
}  // namespace lbmlsm::fluid
