// The implementations of the Eq. (13)/(16) mapping of ShellCoupling (MappingPath, paper
// Sec. II C) against each other and against brute force: PerNode (the links of one fluid node
// over the union of their brick lists, or over its near list, Eq. (16) over the bricks Eq. (13)
// found within D) must give Fast's results bit for bit, for any thread count and with or without
// Verlet-list reuse, and Reference's to round-off.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include <Eigen/Geometry>

#include "fluid_test_support.hpp"
#include "shell_test_support.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"

namespace lbmlsm::fluid {
namespace {

const RelaxationParameters kRelax{-1.0, -1.0};
constexpr double kD = 5.0;  // the paper's cutoff D of Eqs. (13), (16)

// Integer offsets X with r_in ≤ |X| < r_out (paper Sec. III A): shell_test_support.hpp.
using test::shell_offsets;

/// Breathing, drifting and rotating: x = c + d(t) + X (1 + ε(t)), v = ḋ + X ε̇ + ω × X. The
/// drift of 0.1 Δx per step forces list rebuilds every few steps and creates and destroys fluid
/// nodes (new links between rebuilds) every step. (run_path's pace slows the motion, not the
/// velocities: the mapping uses both as given.)
void shell_state(double t, const std::vector<Eigen::Vector3d>& offsets, std::vector<double>& x,
                 std::vector<double>& v) {
  const Eigen::Vector3d centre(19.6, 20.3, 19.8), drift(0.09, -0.04, 0.02), omega(0, 0, 0.003);
  const double strain = 0.012 * std::sin(0.7 * t), rate = 0.012 * 0.7 * std::cos(0.7 * t);
  x.resize(3 * offsets.size());
  v.resize(3 * offsets.size());
  for (std::size_t j = 0; j < offsets.size(); ++j) {
    const Eigen::Vector3d p = centre + drift * t + offsets[j] * (1.0 + strain);
    const Eigen::Vector3d u = drift + offsets[j] * rate + omega.cross(offsets[j]);
    for (int a = 0; a < 3; ++a) {
      x[3 * j + a] = p[a];
      v[3 * j + a] = u[a];
    }
  }
}

struct PathRun {
  std::vector<std::vector<double>> wall_velocities;  // 3 per link, per step
  std::vector<std::vector<double>> weight_sums;      // per link, per step
  std::vector<std::vector<double>> forces;           // 3 per LSM node, per step
  int rebuilds = 0, steps_with_new_links = 0;
  int near_steps = 0, near_steps_with_new_links = 0;  // PerNode: Eq. (13) over the near lists
  Index created = 0, destroyed = 0;
  std::int64_t groups = 0, links = 0, candidate_blocks = 0, evaluated_blocks = 0;
  std::int64_t expected_groups = 0;  // Σ over boundary fluid nodes of ⌈links / 4⌉ (last step)
};

/// `steps` coupling steps of the shell (r = 10 … 17, D = 5) around a fluid in a 40³ box, at
/// times pace·s (pace < 1: slower motion). `check` (optional) is called after each step with
/// the lattice, the coupling, the positions, velocities and the node forces.
template <class Check>
PathRun run_path(MappingPath path, int threads, bool rebuild_every_step, int steps, Check check,
                 double pace = 1.0) {
  const int saved = omp_get_max_threads();
  omp_set_num_threads(threads);
  const Grid grid(40, 40, 40);
  auto lattice = test::make_lattice(test::Kernel::Fast, grid, 1.0, kRelax);
  const auto offsets = shell_offsets(10.0, 10.0 + kD + 2.0);
  std::vector<double> x, v, f(3 * offsets.size());
  shell_state(0.0, offsets, x, v);
  ShellCoupling coupling(*lattice, x, kD, Eigen::Vector3d(19.6, 20.3, 19.8));
  coupling.set_mapping(path);
  coupling.set_rebuild_every_step(rebuild_every_step);
  coupling.initialize(x.data());
  test::randomise(*lattice, 17);
  PathRun out;
  for (int s = 0; s < steps; ++s) {
    shell_state(pace * (s + 1.0), offsets, x, v);
    const CouplingStepReport report = coupling.prepare_step(x.data(), v.data());
    out.rebuilds += report.neighbour_lists_rebuilt ? 1 : 0;
    out.steps_with_new_links += report.new_links > 0 ? 1 : 0;
    out.near_steps += coupling.near_lists_used() ? 1 : 0;
    out.near_steps_with_new_links += coupling.near_lists_used() && report.new_links > 0 ? 1 : 0;
    out.created += report.created;
    out.destroyed += report.destroyed;
    lattice->step();
    coupling.spread_forces(f.data());
    const std::vector<BoundaryLink>& links = lattice->boundary_links();
    std::vector<double> vb, ws;
    for (std::size_t b = 0; b < links.size(); ++b) {
      for (int a = 0; a < 3; ++a) vb.push_back(links[b].wall_velocity[a]);
      ws.push_back(coupling.link_weight_sum(static_cast<Index>(b)));
    }
    out.wall_velocities.push_back(vb);
    out.weight_sums.push_back(ws);
    out.forces.push_back(f);
    check(*lattice, coupling, x, v, f);
  }
  const std::vector<BoundaryLink>& links = lattice->boundary_links();
  for (std::size_t b = 0, e = 0; b < links.size(); b = e) {
    for (e = b; e < links.size() && links[e].node == links[b].node;) ++e;
    out.expected_groups += static_cast<std::int64_t>((e - b + 3) / 4);
  }
  out.groups = coupling.link_groups();
  out.links = static_cast<std::int64_t>(links.size());
  out.candidate_blocks = coupling.candidate_blocks();
  out.evaluated_blocks = coupling.evaluated_blocks();
  omp_set_num_threads(saved);
  return out;
}

PathRun run_path(MappingPath path, int threads, bool rebuild_every_step, int steps,
                 double pace = 1.0) {
  return run_path(
      path, threads, rebuild_every_step, steps,
      [](const FluidLattice&, const ShellCoupling&, const std::vector<double>&,
         const std::vector<double>&, const std::vector<double>&) {},
      pace);
}

/// Bit-for-bit equality of every step's wall velocities, weight sums and node forces.
void expect_identical(const PathRun& a, const PathRun& b, const char* what) {
  ASSERT_EQ(a.forces.size(), b.forces.size()) << what;
  for (std::size_t s = 0; s < a.forces.size(); ++s) {
    ASSERT_EQ(a.wall_velocities[s].size(), b.wall_velocities[s].size()) << what << ", step " << s;
    EXPECT_EQ(std::memcmp(a.wall_velocities[s].data(), b.wall_velocities[s].data(),
                          a.wall_velocities[s].size() * sizeof(double)),
              0)
        << what << ": wall velocities (Eq. 13) differ at step " << s;
    EXPECT_EQ(std::memcmp(a.weight_sums[s].data(), b.weight_sums[s].data(),
                          a.weight_sums[s].size() * sizeof(double)),
              0)
        << what << ": weight sums differ at step " << s;
    EXPECT_EQ(
        std::memcmp(a.forces[s].data(), b.forces[s].data(), a.forces[s].size() * sizeof(double)), 0)
        << what << ": node forces (Eq. 16) differ at step " << s;
  }
}

TEST(MappingPaths, PerNodeEqualsFastBitForBitForAnyThreadCountAndListReuse) {
  // PerNode evaluates each link over the union of its group's brick lists; the extra bricks
  // hold no node within D of that link and add exactly +0, and every sum keeps Fast's order, so
  // the results must be Fast's bit for bit: with 1, 2 and 3 threads, with the lists reused
  // (groups carried across geometry changes) and rebuilt every step. A group missing one brick
  // of one of its links, or a link in the wrong group, changes some v_b or F_j by ≥ 1e-3.
  const int steps = 8;
  const PathRun fast = run_path(MappingPath::Fast, 2, false, steps);
  const PathRun one = run_path(MappingPath::PerNode, 1, false, steps);
  const PathRun two = run_path(MappingPath::PerNode, 2, false, steps);
  const PathRun three = run_path(MappingPath::PerNode, 3, false, steps);
  const PathRun fresh = run_path(MappingPath::PerNode, 2, true, steps);
  expect_identical(fast, one, "PerNode, 1 thread");
  expect_identical(fast, two, "PerNode, 2 threads");
  expect_identical(fast, three, "PerNode, 3 threads");
  expect_identical(fast, fresh, "PerNode, lists rebuilt every step");
  // The reusing run went through both list updates: rebuilds, and new links between them.
  std::printf(
      "[ per-node ] %lld links in %lld groups; %lld blocks, %lld evaluated; "
      "%d rebuilds, %d steps with new links, %lld created, %lld destroyed\n",
      static_cast<long long>(two.links), static_cast<long long>(two.groups),
      static_cast<long long>(two.candidate_blocks), static_cast<long long>(two.evaluated_blocks),
      two.rebuilds, two.steps_with_new_links, static_cast<long long>(two.created),
      static_cast<long long>(two.destroyed));
  EXPECT_GE(two.rebuilds, 1);
  EXPECT_LT(two.rebuilds, steps);
  EXPECT_EQ(two.near_steps, 0);  // at 0.1 Δx per step every snapshot is stale: over the unions
  EXPECT_GE(two.steps_with_new_links, 3);
  EXPECT_GT(two.created, 0);
  EXPECT_GT(two.destroyed, 0);
  // Groups: ⌈n/4⌉ per fluid node with n links; each link is evaluated over at least its own
  // blocks, and the union costs more than the lists but less than 1.5× (measured 1.13 at paper
  // scale).
  EXPECT_EQ(two.groups, two.expected_groups);
  EXPECT_LT(two.groups, two.links / 2);
  EXPECT_GT(two.evaluated_blocks, two.candidate_blocks);
  EXPECT_LT(two.evaluated_blocks, 3 * two.candidate_blocks / 2);
  EXPECT_EQ(fast.groups, 0);
  EXPECT_EQ(fast.evaluated_blocks, fast.candidate_blocks);
}

TEST(MappingPaths, PerNodeNearListsEqualFastBitForBitForAnyThreadCount) {
  // The same shell at a fifth of the pace (drift 0.02 Δx per step): PerNode's Eq. (13) runs over
  // its near lists (the union's bricks within D + 0.1 of a link at a snapshot) until some node
  // moved 0.09 from the snapshot, and groups with a new union between snapshots make their near
  // list from the snapshot positions. Fast's results bit for bit, for 1, 2 and 3 threads (a
  // snapshot never renewed made them differ from step 7).
  const int steps = 14;
  const double pace = 0.2;
  const PathRun fast = run_path(MappingPath::Fast, 2, false, steps, pace);
  const PathRun one = run_path(MappingPath::PerNode, 1, false, steps, pace);
  const PathRun two = run_path(MappingPath::PerNode, 2, false, steps, pace);
  const PathRun three = run_path(MappingPath::PerNode, 3, false, steps, pace);
  expect_identical(fast, one, "PerNode near lists, 1 thread");
  expect_identical(fast, two, "PerNode near lists, 2 threads");
  expect_identical(fast, three, "PerNode near lists, 3 threads");
  std::printf(
      "[ near lists ] %d of %d passes over the near lists, %d of them with new links; %d "
      "rebuilds, %d steps with new links\n",
      two.near_steps, steps, two.near_steps_with_new_links, two.rebuilds,
      two.steps_with_new_links);
  // Both ways through the pass, and new unions between snapshots.
  EXPECT_GE(two.near_steps, steps / 2);
  EXPECT_LT(two.near_steps, steps);
  EXPECT_GE(two.near_steps_with_new_links, 1);
  EXPECT_EQ(one.near_steps, two.near_steps);
  EXPECT_EQ(fast.near_steps, 0);
}

TEST(MappingPaths, PerNodeEqualsReferenceAndBruteForceToRoundOff) {
  // Eq. (13): v_b = Σ_j v_j d_jb⁻² / Σ_j d_jb⁻², and Eq. (16): F_j = Σ_b F̄_b d_jb⁻² / Σ_k d_kb⁻²,
  // both over the LSM nodes within D of r_b, summed by brute force over all nodes in index order
  // at 1 thread; and Reference's 4-lane sums at 2 threads. All differ by round-off only
  // (another order of the same sums of ~300 positive terms). Measured: brute force 2.3e-15 of max
  // |v_b|, 2.2e-15 relative in Σ 1/d², 3.8e-16 of max |F̄_b| in F_j, Σ_j F_j − Σ_b F̄_b 3.1e-15
  // of Σ |F̄_b|; Reference 1.1e-15 of max |v_b|, 5.4e-16 of max |F_j|. Bounds 1e-14 (1e-13 for
  // the sum; a wrong node set or weight moves them by > 1e-6).
  const int steps = 4;
  double dv_brute = 0.0, dw_brute = 0.0, df_brute = 0.0, dsum = 0.0;
  const auto brute = [&](const FluidLattice& lattice, const ShellCoupling& coupling,
                         const std::vector<double>& x, const std::vector<double>& v,
                         const std::vector<double>& f) {
    const std::size_t n = x.size() / 3;
    const auto node = [&](const std::vector<double>& p, std::size_t j) {
      return Eigen::Vector3d(p[3 * j], p[3 * j + 1], p[3 * j + 2]);
    };
    std::vector<double> force(3 * n, 0.0);
    double vmax = 0.0, fmax = 0.0, dv = 0.0;
    Eigen::Vector3d scale = Eigen::Vector3d::Zero(), nodes = Eigen::Vector3d::Zero();
    const std::vector<BoundaryLink>& links = lattice.boundary_links();
    for (std::size_t b = 0; b < links.size(); ++b) {
      const BoundaryLink& l = links[b];
      double sum = 0.0;
      Eigen::Vector3d sv = Eigen::Vector3d::Zero();
      for (std::size_t j = 0; j < n; ++j) {
        const double d2 = (node(x, j) - l.midpoint).squaredNorm();
        if (d2 > kD * kD) continue;
        sum += 1.0 / d2;  // Eq. (13)
        sv += node(v, j) / d2;
      }
      ASSERT_GT(sum, 0.0);
      for (std::size_t j = 0; j < n; ++j) {
        const double d2 = (node(x, j) - l.midpoint).squaredNorm();
        if (d2 <= kD * kD)
          for (int a = 0; a < 3; ++a) force[3 * j + a] += l.force[a] / d2 / sum;  // Eq. (16)
      }
      vmax = std::max(vmax, (sv / sum).cwiseAbs().maxCoeff());
      dv = std::max(dv, (l.wall_velocity - sv / sum).cwiseAbs().maxCoeff());
      const double w = coupling.link_weight_sum(static_cast<Index>(b));
      dw_brute = std::max(dw_brute, std::abs(w - sum) / sum);
      fmax = std::max(fmax, l.force.cwiseAbs().maxCoeff());
      scale += l.force.cwiseAbs();
    }
    dv_brute = std::max(dv_brute, dv / vmax);
    for (std::size_t k = 0; k < f.size(); ++k) {
      df_brute = std::max(df_brute, std::abs(f[k] - force[k]) / fmax);
      nodes[static_cast<Index>(k % 3)] += f[k];
    }
    // Σ_j F_j = Σ_b F̄_b: the weights of each link sum to one.
    dsum = std::max(dsum, (nodes - lattice.total_boundary_force()).norm() / scale.norm());
  };
  run_path(MappingPath::PerNode, 1, false, 2, brute);
  std::printf(
      "[ per-node vs brute force ] max |dv_b| / max |v_b| = %.2e, max relative "
      "d(sum 1/d^2) = %.2e, max |dF_j| / max |F_b| = %.2e, |sum_j F_j - sum_b F_b| / "
      "sum |F_b| = %.2e\n",
      dv_brute, dw_brute, df_brute, dsum);
  EXPECT_LT(dv_brute, 1e-14);
  EXPECT_LT(dw_brute, 1e-14);
  EXPECT_LT(df_brute, 1e-14);
  EXPECT_LT(dsum, 1e-13);

  const PathRun a = run_path(MappingPath::PerNode, 2, false, steps);
  const PathRun r = run_path(MappingPath::Reference, 2, false, steps);
  double dv = 0, vmax = 0, df = 0, fmax = 0, dw = 0;
  for (int s = 0; s < steps; ++s) {
    const auto u = static_cast<std::size_t>(s);
    ASSERT_EQ(a.wall_velocities[u].size(), r.wall_velocities[u].size());
    for (std::size_t k = 0; k < a.wall_velocities[u].size(); ++k) {
      dv = std::max(dv, std::abs(a.wall_velocities[u][k] - r.wall_velocities[u][k]));
      vmax = std::max(vmax, std::abs(r.wall_velocities[u][k]));
    }
    for (std::size_t b = 0; b < a.weight_sums[u].size(); ++b)
      dw = std::max(dw, std::abs(a.weight_sums[u][b] - r.weight_sums[u][b]) / r.weight_sums[u][b]);
    for (std::size_t k = 0; k < a.forces[u].size(); ++k) {
      df = std::max(df, std::abs(a.forces[u][k] - r.forces[u][k]));
      fmax = std::max(fmax, std::abs(r.forces[u][k]));
    }
  }
  std::printf(
      "[ per-node vs reference ] max |dv_b| / max |v_b| = %.2e, max |dF_j| / max |F_j| = "
      "%.2e, max relative d(sum 1/d^2) = %.2e\n",
      dv / vmax, df / fmax, dw);
  EXPECT_GT(vmax, 0.0);
  EXPECT_GT(fmax, 0.0);
  EXPECT_LT(dv, 1e-14 * vmax);
  EXPECT_LT(df, 1e-14 * fmax);
  EXPECT_LT(dw, 1e-14);
}

}  // namespace
}  // namespace lbmlsm::fluid
