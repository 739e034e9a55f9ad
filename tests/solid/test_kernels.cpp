// The fast spring kernels (issue 9) against the plain reference kernel: the plane-sweep force
// kernel (each spring once, bond runs) equals the reference gather kernel to the round-off of the
// per-node sums, and the fused leapfrog Verlet sweep equals a textbook velocity Verlet written
// here with the reference kernel to accumulated round-off.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <random>
#include <tuple>

#include "lbmlsm/solid/lattice_spring_solver.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "solid_test_support.hpp"

namespace lbmlsm::solid {
namespace {

constexpr double kE = 67.5, kRho = 11.25;
constexpr double kUnitRoundoff = std::numeric_limits<double>::epsilon() / 2.0;  // u = 2^-53

bool bitwise_equal(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

// Σ_j |k (1 − r0/|d|) d_c| over the springs of each node (component c), computed here from the
// sites alone (own lattice lookup, not the network's tables): the scale of the round-off of a sum
// of those terms.
NodeArrays abs_term_sums(const SpringNetwork& net, const NodeArrays& x) {
  std::map<std::tuple<int, int, int>, std::size_t> index;
  for (std::size_t i = 0; i < net.node_count(); ++i) {
    const Eigen::Vector3i& s = net.sites()[i];
    index[{s.x(), s.y(), s.z()}] = i;
  }
  NodeArrays sums;
  sums.resize(net.node_count());
  for (std::size_t i = 0; i < net.node_count(); ++i) {
    const Eigen::Vector3i& s = net.sites()[i];
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dz = -1; dz <= 1; ++dz) {
          const int n2 = dx * dx + dy * dy + dz * dz;
          if (n2 == 0 || n2 == 3) continue;  // {100} and {110} only
          const auto it = index.find({s.x() + dx, s.y() + dy, s.z() + dz});
          if (it == index.end()) continue;
          const std::size_t j = it->second;
          const Eigen::Vector3d d(x.x[j] - x.x[i], x.y[j] - x.y[i], x.z[j] - x.z[i]);
          const double c = net.spring_constant() * (1.0 - std::sqrt(double(n2)) / d.norm());
          sums.x[i] += std::abs(c * d.x());
          sums.y[i] += std::abs(c * d.y());
          sums.z[i] += std::abs(c * d.z());
        }
      }
    }
  }
  return sums;
}

// Both kernels add the same ≤ 18 bond terms per node and component; each bond term has the same
// bits in both (same expression; the − end is the exact negation), up to the one rounding of the
// product c·d_c that a fused multiply-add may skip (≤ u|term|). Only the summation order differs,
// and a recursive sum of n = 18 terms has |error| ≤ γ_17 Σ|terms| with γ_17 = 17u/(1 − 17u)
// (Higham, Accuracy and Stability, Eq. 4.4), so |F_sweep − F_ref| ≤ (2γ_17 + 2u) Σ|terms| < 40u
// Σ|terms|. Measured worst ratio: see the [measured] line (≈ 2–4 u).
void expect_sweep_matches_reference(const SpringNetwork& net, const NodeArrays& x,
                                    const char* what) {
  NodeArrays fast, ref;
  net.compute_spring_forces(x, fast);
  net.reference_spring_forces(x, ref);
  const NodeArrays scale = abs_term_sums(net, x);
  double worst = 0.0;  // max |ΔF| / (u Σ|terms|)
  int bad = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double diff[3] = {fast.x[i] - ref.x[i], fast.y[i] - ref.y[i], fast.z[i] - ref.z[i]};
    const double sum[3] = {scale.x[i], scale.y[i], scale.z[i]};
    for (int c = 0; c < 3; ++c) {
      const double bound = 40.0 * kUnitRoundoff * sum[c];
      if (sum[c] > 0.0) worst = std::max(worst, std::abs(diff[c]) / (kUnitRoundoff * sum[c]));
      if (!(std::abs(diff[c]) <= bound) && bad++ < 5) {
        ADD_FAILURE() << what << ": node " << i << " component " << c
                      << ": sweep - reference = " << diff[c] << ", bound " << bound;
      }
    }
  }
  EXPECT_EQ(bad, 0) << what;
  LBMLSM_REPORT("%s: %zu nodes, worst |F_sweep - F_ref| = %.2f u sum|bond terms| (bound 40 u)",
                what, x.size(), worst);
}

TEST(SolidKernels, PlaneSweepForcesMatchReferenceKernel) {
  // The paper-like shell (two runs per row, rows of every length) and a full box (long rows,
  // every slot present), both displaced well into the nonlinear regime.
  const SpringNetwork shell(spherical_shell_sites(12.0, 4.0), Eigen::Vector3d(50.5, 50.25, 49.75),
                            kE, kRho);
  ASSERT_TRUE(shell.plane_sweep());
  expect_sweep_matches_reference(shell, test::perturbed(shell.reference_positions(), 0.1, 5),
                                 "shell R=12 h=4");
  const SpringNetwork box(test::box_sites(7, 5, 300), Eigen::Vector3d(0.3, -1.7, 2.9), kE, kRho);
  ASSERT_TRUE(box.plane_sweep());  // rows of 300 > the 256-bond run limit: split runs
  expect_sweep_matches_reference(box, test::perturbed(box.reference_positions(), 0.1, 6),
                                 "box 7x5x300");
  // Sorted by x but shuffled inside each plane: runs of one or a few bonds, overlapping runs of
  // any slot, in-plane j < i.
  std::vector<Eigen::Vector3i> sites = test::box_sites(5, 6, 7);
  std::mt19937 rng(7);
  for (std::size_t p = 0; p < 5; ++p)
    std::shuffle(sites.begin() + p * 42, sites.begin() + (p + 1) * 42, rng);
  const SpringNetwork shuffled(sites, Eigen::Vector3d::Zero(), kE, kRho);
  ASSERT_TRUE(shuffled.plane_sweep());
  expect_sweep_matches_reference(shuffled, test::perturbed(shuffled.reference_positions(), 0.1, 8),
                                 "box 5x6x7 shuffled in planes");
  // Not sorted by x: the fallback is the reference kernel itself.
  std::vector<Eigen::Vector3i> reversed = test::box_sites(4, 5, 6);
  std::reverse(reversed.begin(), reversed.end());
  const SpringNetwork unsorted(reversed, Eigen::Vector3d::Zero(), kE, kRho);
  EXPECT_FALSE(unsorted.plane_sweep());
  const NodeArrays xu = test::perturbed(unsorted.reference_positions(), 0.1, 9);
  NodeArrays fast, ref;
  unsorted.compute_spring_forces(xu, fast);
  unsorted.reference_spring_forces(xu, ref);
  EXPECT_TRUE(bitwise_equal(fast.x, ref.x) && bitwise_equal(fast.y, ref.y) &&
              bitwise_equal(fast.z, ref.z));
}

// Textbook velocity Verlet, Eq. (11), with the reference kernel: r += vΔt + ½aΔt², v += ½aΔt,
// a = (F + F_ext)/M, v += ½aΔt, with a(t) refreshed from the current external force.
void textbook_verlet(const SpringNetwork& net, NodeArrays& x, NodeArrays& v, const NodeArrays& e,
                     double dt, int steps) {
  NodeArrays f, a;
  net.reference_spring_forces(x, f);
  a.resize(x.size());
  const double inv_m = 1.0 / net.node_mass();
  auto accelerate = [&] {
    for (std::size_t i = 0; i < x.size(); ++i) {
      a.x[i] = (f.x[i] + e.x[i]) * inv_m;
      a.y[i] = (f.y[i] + e.y[i]) * inv_m;
      a.z[i] = (f.z[i] + e.z[i]) * inv_m;
    }
  };
  accelerate();
  for (int s = 0; s < steps; ++s) {
    for (std::size_t i = 0; i < x.size(); ++i) {
      x.x[i] += v.x[i] * dt + 0.5 * a.x[i] * dt * dt;
      x.y[i] += v.y[i] * dt + 0.5 * a.y[i] * dt * dt;
      x.z[i] += v.z[i] * dt + 0.5 * a.z[i] * dt * dt;
      v.x[i] += 0.5 * a.x[i] * dt;
      v.y[i] += 0.5 * a.y[i] * dt;
      v.z[i] += 0.5 * a.z[i] * dt;
    }
    net.reference_spring_forces(x, f);
    accelerate();
    for (std::size_t i = 0; i < x.size(); ++i) {
      v.x[i] += 0.5 * a.x[i] * dt;
      v.y[i] += 0.5 * a.y[i] * dt;
      v.z[i] += 0.5 * a.z[i] * dt;
    }
  }
}

// The fused sweep reorders the roundings of Verlet (one kick of Δt instead of two of Δt/2, the
// drift from the half-step velocity) and of the force sums, nothing else; a wrong kick, a missed
// or doubled drift of a thread's first plane, or a stale carry would change r by ~Δt·v ~ 1e-3.
// On the R = 12 shell at ω_max Δt = 1.36 (4 substeps of the paper's material), 3 coupling steps
// with external forces (12 LSM steps, also on 2 threads: a thread boundary plane), recorded by
// this test: max |Δr| = 2.1e-14 = 0.25 u·max|r| per LSM step (|r| ≈ 64) and max |Δv| = 6.8e-14
// = 0.8 u·max|r| per step. Bounds: 3 u·max|r| and 8 u·max|r| per LSM step (2.5e-13 and 6.8e-13,
// 10–12x margins).
TEST(SolidKernels, FusedVerletMatchesTextbookVelocityVerlet) {
  const SpringNetwork net(spherical_shell_sites(12.0, 4.0), Eigen::Vector3d(50.5, 50.25, 49.75), kE,
                          kRho);
  const int substeps = 4, coupling_steps = 3;
  const double dt = 1.0 / substeps;
  const NodeArrays x0 = test::perturbed(net.reference_positions(), 0.05, 21);
  NodeArrays v0;
  v0.resize(x0.size());
  v0 = test::perturbed(v0, 0.01, 22);
  const NodeArrays e = test::perturbed(v0, 0.3, 23);  // ~ 1e-1 force units, on top of v0 noise

  NodeArrays x_ref = x0, v_ref = v0;
  textbook_verlet(net, x_ref, v_ref, e, dt, substeps * coupling_steps);
  double r_max = 0.0;
  for (std::size_t i = 0; i < x0.size(); ++i)
    r_max = std::max({r_max, std::abs(x_ref.x[i]), std::abs(x_ref.y[i]), std::abs(x_ref.z[i])});
  const double bound_r = 3.0 * kUnitRoundoff * r_max * substeps * coupling_steps;
  const double bound_v = 8.0 * kUnitRoundoff * r_max * substeps * coupling_steps;

  const int default_threads = omp_get_max_threads();
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    LatticeSpringSolver solver(net, substeps, 1.0);
    solver.set_state(x0, v0);
    solver.external_forces() = e;
    for (int n = 0; n < coupling_steps; ++n) solver.advance();
    double dr = 0.0, dv = 0.0;
    for (std::size_t i = 0; i < x0.size(); ++i) {
      dr = std::max({dr, std::abs(solver.positions().x[i] - x_ref.x[i]),
                     std::abs(solver.positions().y[i] - x_ref.y[i]),
                     std::abs(solver.positions().z[i] - x_ref.z[i])});
      dv = std::max({dv, std::abs(solver.velocities().x[i] - v_ref.x[i]),
                     std::abs(solver.velocities().y[i] - v_ref.y[i]),
                     std::abs(solver.velocities().z[i] - v_ref.z[i])});
    }
    LBMLSM_REPORT(
        "fused vs textbook Verlet, %d threads, %d LSM steps: max |dr| = %.2e, "
        "max |dv| = %.2e (bounds %.2e, %.2e)",
        threads, substeps * coupling_steps, dr, dv, bound_r, bound_v);
    EXPECT_LT(dr, bound_r) << threads << " threads";
    EXPECT_LT(dv, bound_v) << threads << " threads";
    // The cached forces and accelerations are those of the final positions, exactly.
    NodeArrays f;
    net.compute_spring_forces(solver.positions(), f);
    EXPECT_TRUE(bitwise_equal(f.x, solver.spring_forces().x) &&
                bitwise_equal(f.y, solver.spring_forces().y) &&
                bitwise_equal(f.z, solver.spring_forces().z));
  }
  omp_set_num_threads(default_threads);
}

}  // namespace
}  // namespace lbmlsm::solid
