// Test 7: the highest normal-mode frequency and the velocity-Verlet stability check.
//
// Infinite-lattice dynamical matrix of the {100}+{110} network:
//   D(q)_αβ = (k/M) Σ_j n_α n_β (1 − cos q·e_j)   (18 neighbours e_j, n = e/|e|).
// Its maximum is the longitudinal mode at q = (π,0,0): D_xx = (k/M)[2·2 + 8·½·2] = 12k/M.
// A finite network's spectrum lies below it (removing springs only lowers the Rayleigh
// quotient); near the maximum D ≈ 12 − 3δx² − δy² − δz² (k/M) with δ ~ π/L, so a 24³ cube is
// within ~5π²/(12·24²) ≈ 0.7 % of 12k/M.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/solid/lattice_spring_solver.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "lbmlsm/solid/time_step_stability.hpp"
#include "solid_test_support.hpp"

namespace lbmlsm::solid {
namespace {

constexpr double kE = 67.5, kRho = 11.25;  // k = 27, M = 11.25: 12k/M = 28.8, ω = 5.3666

TEST(SolidStability, MaxEigenvalueOfLargeCubeIsTwelveKOverM) {
  const SpringNetwork net(test::box_sites(24, 24, 24), Eigen::Vector3d::Zero(), kE, kRho);
  const double k_over_m = 0.4 * kE / kRho;  // k = 2E/5, M = ρ_s (Sec. II B), not the network's
  const double estimate = net.estimate_max_eigenvalue();
  const double bound = net.gershgorin_max_eigenvalue();
  const double deficit = 5.0 * std::numbers::pi * std::numbers::pi / (12.0 * 24.0 * 24.0);
  LBMLSM_REPORT("24^3 cube: Lanczos lambda_max = %.6f = %.5f x 12k/M (finite-size estimate "
                "1 - %.5f); Gershgorin %.4f = %.4f k/M",
                estimate, estimate / (12.0 * k_over_m), deficit, bound, bound / k_over_m);
  // Below 12k/M by the finite-size deficit estimated in the header (0.714 %; measured 0.709 %):
  // within ±0.3 % of it, so a 1 % error in k or M fails.
  EXPECT_NEAR(estimate / (12.0 * k_over_m), 1.0 - deficit, 0.003);
  EXPECT_LE(estimate, 12.0 * k_over_m * (1.0 + 1e-12));  // finite network ≤ infinite lattice
  EXPECT_GE(bound, estimate);
  // Full node: |D_αα| = 6k/M, Σ|off-diagonal| = 10k/M.
  EXPECT_NEAR(bound / k_over_m, 16.0, 1e-12);

  // The zone-boundary mode itself: u_x = (−1)^i has Rayleigh quotient close to 12k/M
  // (less only through the missing springs at the free faces), and the Lanczos value beats it.
  NodeArrays u, du;
  u.resize(net.node_count());
  for (std::size_t i = 0; i < u.size(); ++i) u.x[i] = (net.sites()[i].x() % 2 == 0) ? 1.0 : -1.0;
  net.apply_dynamical_matrix(u, du);
  double num = 0.0, den = 0.0;
  for (std::size_t i = 0; i < u.size(); ++i) {
    num += u.x[i] * du.x[i];
    den += u.x[i] * u.x[i];
  }
  EXPECT_LE(num / den, estimate);
  EXPECT_GT(num / den, 0.85 * 12.0 * k_over_m);
}

TEST(SolidStability, GershgorinBoundsEstimateOnShell) {
  const SpringNetwork net(spherical_shell_sites(12.0, 4.0), Eigen::Vector3d::Zero(), kE, kRho);
  const double estimate = net.estimate_max_eigenvalue();
  EXPECT_GE(net.gershgorin_max_eigenvalue(), estimate);
  EXPECT_LE(estimate, 12.0 * net.spring_constant() / net.node_mass() * (1.0 + 1e-12));
  // More iterations can only raise the extreme Ritz value towards the maximum.
  EXPECT_LE(net.estimate_max_eigenvalue(30), estimate * (1.0 + 1e-12));
}

// check_stability() stops the Lanczos iteration once 1.02 × the estimate reaches the rigorous
// bound (then the bound decides): on a large network the same ω_max and substeps as the full 300
// iterations, for a few of them. The 24³ cube's λ_max is 0.9929 × 12k/M, so 1.02² × it exceeds
// the lattice bound 12k/M and the stop applies.
TEST(SolidStability, LanczosStopsOnceTheBoundDecidesWithTheSameOmegaMax) {
  const SpringNetwork net(test::box_sites(24, 24, 24), Eigen::Vector3d::Zero(), kE, kRho);
  int full_iterations = 0;
  const double full = net.estimate_max_eigenvalue(
      300, std::numeric_limits<double>::infinity(), &full_iterations);
  EXPECT_EQ(full_iterations, 300);
  EXPECT_EQ(full, net.estimate_max_eigenvalue());  // the default: no stop, same bits
  const double bound = std::min(net.gershgorin_max_eigenvalue(), net.lattice_max_eigenvalue());
  ASSERT_GT(1.02 * std::sqrt(full), std::sqrt(bound));  // the bound decides on this network

  const StabilityReport r = check_stability(net, 0);
  LBMLSM_REPORT("24^3 cube: check_stability stopped after %d Lanczos steps at estimate %.6f "
                "(full 300: %.6f), omega_max %.9f = bound %.9f",
                r.lanczos_iterations, r.omega_max_estimate * r.omega_max_estimate, full,
                r.omega_max, r.omega_max_bound);
  EXPECT_LT(r.lanczos_iterations, 100);
  EXPECT_EQ(r.lanczos_iterations % 5, 0);  // tested every 5 steps
  // The partial estimate is below the full one (Ritz values grow) and has reached bound/1.02².
  EXPECT_LE(r.omega_max_estimate * r.omega_max_estimate, full * (1.0 + 1e-12));
  EXPECT_GE(1.02 * r.omega_max_estimate, r.omega_max_bound);
  // The decision is the one the full iteration gives, bit for bit.
  EXPECT_EQ(r.omega_max, std::min(1.02 * std::sqrt(full), std::sqrt(bound)));
  EXPECT_EQ(r.omega_max, r.omega_max_bound);
  EXPECT_EQ(r.substeps, choose_substeps(std::sqrt(bound), 1.0));

  // A stop value never reached runs all iterations; one reached at once stops at the first test.
  int used = 0;
  EXPECT_EQ(net.estimate_max_eigenvalue(40, 2.0 * bound, &used), net.estimate_max_eigenvalue(40));
  EXPECT_EQ(used, 40);
  EXPECT_GE(net.estimate_max_eigenvalue(300, 0.0, &used), 0.0);
  EXPECT_EQ(used, 5);
}

std::string failure(const SpringNetwork& net, int substeps, double dt = 1.0) {
  try {
    check_stability(net, substeps, dt);
  } catch (const lbmlsm::Error& e) {
    return e.what();
  }
  return "";
}

// The paper's material, E = 67.5 and ρ_s = 11.25, with one LSM step per LBM step is unstable:
// ω_max ≈ √(12k/M) = 5.37 > 2. Smallest stable count: ⌈ω_max/2⌉ = 3; the automatic choice,
// ω_maxΔt ≤ kAutomaticOmegaDt = 1.8 with ω_max ≤ √(12k/M) (rigorous), also gives 3.
TEST(SolidStability, PaperMaterialRefusedAtOneAndTwoSubsteps) {
  const SpringNetwork net(spherical_shell_sites(12.0, 4.0), Eigen::Vector3d::Zero(), kE, kRho);
  for (int n : {1, 2}) {
    const std::string msg = failure(net, n);
    ASSERT_FALSE(msg.empty()) << "substeps " << n << " accepted";
    for (const char* part : {"E = 67.5", "rho_s = 11.25", "k = 2E/5 = 27", "M = 11.25",
                             "omega_max = ", "substeps = ", "2/omega_max", "substeps >= 3"}) {
      EXPECT_NE(msg.find(part), std::string::npos) << "missing '" << part << "' in: " << msg;
    }
    if (n == 1) LBMLSM_REPORT("substeps 1 refused: %s", msg.c_str());
  }
  for (int n : {3, 4, 8}) {
    const StabilityReport r = check_stability(net, n);
    EXPECT_EQ(r.substeps, n);
    EXPECT_DOUBLE_EQ(r.lsm_time_step, 1.0 / n);
    EXPECT_LT(r.omega_max * r.lsm_time_step, 2.0);
  }
  const StabilityReport chosen = check_stability(net, 0);
  LBMLSM_REPORT(
      "R=12 h=4 shell: omega_max = %.5f (estimate %.5f, bound %.5f, sqrt(12k/M) = %.5f), limit dt "
      "= %.5f, chosen substeps %d",
      chosen.omega_max, chosen.omega_max_estimate, chosen.omega_max_bound,
      std::sqrt(12.0 * net.spring_constant() / net.node_mass()), chosen.stability_limit_dt,
      chosen.substeps);
  EXPECT_EQ(chosen.substeps, 3);
  // Independent bracket of this shell's ω_max² (too large for a dense eigensolver): above the
  // Rayleigh quotient of the zone-boundary trial vector u_x = (−1)^x, evaluated here from the
  // bonds (test's own offsets, k = 2E/5, M = ρ_s), and below the infinite lattice's 12k/M. Any
  // ω in [√RQ, √(12k/M)] gives ⌈ω/1.8⌉ = 3 substeps at Δt_coupling = 1, so 3 is fixed by the
  // theory, not by the estimate; one substep fewer (2) would be ω_maxΔt ≥ 2.5, unstable.
  const std::vector<Eigen::Vector3i> sites = spherical_shell_sites(12.0, 4.0);
  const auto index = test::site_index(sites);
  double energy2 = 0.0;  // Σ_bonds k (n·(u_j − u_i))², each bond seen from both ends
  for (const Eigen::Vector3i& x : sites) {
    for (const Eigen::Vector3i& e : test::spring_offsets()) {
      const Eigen::Vector3i y = x + e;
      if (index.find({y.x(), y.y(), y.z()}) == index.end()) continue;
      const double du = ((y.x() % 2 == 0) ? 1.0 : -1.0) - ((x.x() % 2 == 0) ? 1.0 : -1.0);
      const double proj = e.cast<double>().normalized().x() * du;
      energy2 += 0.5 * (0.4 * kE) * proj * proj;
    }
  }
  const double rayleigh = energy2 / (kRho * static_cast<double>(sites.size()));
  const double top = 12.0 * 0.4 * kE / kRho;
  LBMLSM_REPORT("R=12 h=4 shell: zone-boundary Rayleigh quotient %.5f = %.4f x 12k/M <= Lanczos "
                "%.5f <= 12k/M = %.5f",
                rayleigh, rayleigh / top, chosen.omega_max_estimate * chosen.omega_max_estimate,
                top);
  EXPECT_LE(rayleigh, chosen.omega_max_estimate * chosen.omega_max_estimate);
  EXPECT_LE(chosen.omega_max_estimate * chosen.omega_max_estimate, top * (1.0 + 1e-12));
  EXPECT_EQ(static_cast<int>(std::ceil(std::sqrt(rayleigh) / kAutomaticOmegaDt)), 3);
  EXPECT_EQ(static_cast<int>(std::ceil(std::sqrt(top) / kAutomaticOmegaDt)), 3);
  EXPECT_GT(std::sqrt(rayleigh) * 0.5, 2.0);  // 2 substeps: unstable by the bracket alone
  EXPECT_LE(chosen.omega_max * chosen.lsm_time_step, kAutomaticOmegaDt);
  // ω_max is the smaller of 1.02 × Lanczos and the rigorous bound, here the lattice's √(12k/M)
  // (1.02 × Lanczos is above it on this shell: the finite-size deficit is below 4 %).
  EXPECT_DOUBLE_EQ(chosen.omega_max_bound, std::sqrt(top));
  EXPECT_DOUBLE_EQ(chosen.omega_max,
                   std::min(1.02 * chosen.omega_max_estimate, chosen.omega_max_bound));
  EXPECT_LE(chosen.omega_max, chosen.omega_max_bound);
  EXPECT_DOUBLE_EQ(chosen.stability_limit_dt, 2.0 / chosen.omega_max);
  EXPECT_THROW(check_stability(net, -1), lbmlsm::Error);
}

// Independent ω_max: the largest eigenvalue of the dense dynamical matrix assembled in the test
// from the paper's definitions (solid_test_support.hpp, no solver code) and diagonalised by
// Eigen, on networks small enough for that: a 6³ cube, a 7×5×4 box and an R = 3.5, h = 2 shell
// (308 nodes, staircase surface). The Lanczos estimate must reproduce it (300 iterations on
// ≤ 924 degrees of freedom: measured agreement ≤ 2.7e-14 relative), check_stability must apply
// its documented safety factor 1.02 to it, and the refusal must sit exactly at ω_max Δt = 2
// with ω_max = 1.02 × the independent value.
struct SmallNetwork {
  const char* name;
  std::vector<Eigen::Vector3i> sites;
};

std::vector<SmallNetwork> small_networks() {
  return {{"6^3 cube", test::box_sites(6, 6, 6)},
          {"7x5x4 box", test::box_sites(7, 5, 4)},
          {"R=3.5 h=2 shell", spherical_shell_sites(3.5, 2.0)}};
}

double dense_max_eigenvalue(const std::vector<Eigen::Vector3i>& sites) {
  const Eigen::MatrixXd D = test::dense_dynamical_matrix(sites, kE, kRho);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> solver(D, Eigen::EigenvaluesOnly);
  return solver.eigenvalues().maxCoeff();
}

TEST(SolidStability, OmegaMaxMatchesDenseEigensolver) {
  for (const SmallNetwork& s : small_networks()) {
    const SpringNetwork net(s.sites, Eigen::Vector3d::Zero(), kE, kRho);
    const double lambda = dense_max_eigenvalue(s.sites);
    const double estimate = net.estimate_max_eigenvalue();
    const StabilityReport r = check_stability(net, 0);
    LBMLSM_REPORT("%s (%zu nodes): dense lambda_max = %.12f = %.6f x 12k/M, Lanczos %.12f "
                  "(rel. diff %.1e), omega_max = %.9f = %.9f x sqrt(lambda)",
                  s.name, s.sites.size(), lambda, lambda / (12.0 * 0.4 * kE / kRho), estimate,
                  estimate / lambda - 1.0, r.omega_max, r.omega_max / std::sqrt(lambda));
    EXPECT_NEAR(estimate / lambda, 1.0, 2e-13) << s.name;  // 7x the measured 2.7e-14
    EXPECT_LE(lambda, 12.0 * 0.4 * kE / kRho * (1.0 + 1e-12)) << s.name;  // ≤ infinite lattice
    EXPECT_NEAR(r.omega_max / std::sqrt(lambda), 1.02, 1e-12) << s.name;
    EXPECT_GE(net.gershgorin_max_eigenvalue(), lambda) << s.name;
    EXPECT_GE(net.lattice_max_eigenvalue(), lambda) << s.name;
    EXPECT_DOUBLE_EQ(net.lattice_max_eigenvalue(), 12.0 * 0.4 * kE / kRho) << s.name;
  }
}

// Exact boundary: with the coupling step tuned so that ω_max Δt/n straddles 2 by 1e-9, ω_max
// from the dense eigensolver (times the safety factor 1.02), not from check_stability.
TEST(SolidStability, ExactBoundary) {
  for (const SmallNetwork& s : small_networks()) {
    const SpringNetwork net(s.sites, Eigen::Vector3d::Zero(), kE, kRho);
    const double omega = 1.02 * std::sqrt(dense_max_eigenvalue(s.sites));
    for (int n : {1, 3, 4}) {
      const double limit_coupling_dt = 2.0 * n / omega;  // ω (Δt_c/n) = 2
      EXPECT_NO_THROW(check_stability(net, n, limit_coupling_dt * (1.0 - 1e-9))) << s.name << n;
      EXPECT_FALSE(failure(net, n, limit_coupling_dt * (1.0 + 1e-9)).empty()) << s.name << n;
    }
  }
  // choose_substeps: smallest n with ω Δt / n ≤ target, including exact ties.
  EXPECT_EQ(choose_substeps(5.3666, 1.0), 3);  // 5.3666/3 = 1.789 ≤ 1.8 (the default target)
  EXPECT_EQ(choose_substeps(5.3666, 1.0, 1.5), 4);  // 5.3666/4 = 1.34
  EXPECT_EQ(choose_substeps(6.0, 1.0, 1.5), 4);     // 6/4 = 1.5 exactly: allowed
  EXPECT_EQ(choose_substeps(6.0000001, 1.0, 1.5), 5);
  EXPECT_EQ(choose_substeps(5.41, 1.0), 4);  // 5.41/3 = 1.803 > 1.8
  EXPECT_EQ(choose_substeps(1.0, 1.0), 1);
  EXPECT_EQ(choose_substeps(0.0, 1.0), 1);
  EXPECT_EQ(choose_substeps(5.3666, 1.0, 1.0), 6);
  EXPECT_THROW(choose_substeps(1.0, 1.0, 2.0), lbmlsm::Error);
  EXPECT_THROW(choose_substeps(-1.0, 1.0), lbmlsm::Error);
  EXPECT_THROW(choose_substeps(1.0, 0.0), lbmlsm::Error);
}

// The Verlet limit itself, against theory: started in the network's highest normal mode (dense
// eigensolver of the test's own dynamical matrix, 7x5x4 box) with a tiny amplitude a (linear
// regime), velocity Verlet is x_{n+1} = (2 − (ωΔt)²) x_n − x_{n−1} for the mode's amplitude.
//  - ωΔt = 2(1 − 1e-2): x_n = a cos(nφ), cos φ = 1 − (ωΔt)²/2 (x_1 = a cos φ from v_0 = 0),
//    bounded by a for ever;
//  - ωΔt = 2(1 + 1e-2): |x_n| grows like |μ|ⁿ, μ + 1/μ = 2 − (ωΔt)², |μ| = 1.3266 per step.
// Tolerance 1e-4 (relative to a, and on ln|μ|): the geometric nonlinearity is of relative order
// amplitude/Δx ≤ 1e-5 here, and the round-off of r_j − r_i (|r| ≈ 3) is 1e-16·3/a relative:
// 3e-10 at a = 1e-6 (at a = 1e-9 it drifted the phase of 2000 steps by 4e-4, hence 1e-6 there).
// The chosen automatic step (ω_max Δt ≤ 1.8, ω_max ≥ the true value) runs the same start
// bounded too.
TEST(SolidStability, VerletStableBelowTheLimitUnstableBeyond) {
  const std::vector<Eigen::Vector3i> sites = test::box_sites(7, 5, 4);
  const Eigen::MatrixXd D = test::dense_dynamical_matrix(sites, kE, kRho);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(D);
  const Eigen::Index top = D.rows() - 1;  // eigenvalues in increasing order
  const double lambda = eig.eigenvalues()(top);
  const Eigen::VectorXd mode = eig.eigenvectors().col(top);  // unit norm
  const double omega = std::sqrt(lambda);
  const SpringNetwork net(sites, Eigen::Vector3d::Zero(), kE, kRho);
  const NodeArrays& X = net.reference_positions();
  // Mode amplitude after each of `steps` LSM steps of dt from x = X + a·mode, v = 0.
  const auto amplitudes = [&](double a, double dt, int steps) {
    LatticeSpringSolver solver(net, 1, dt);
    NodeArrays x = X, v;
    v.resize(X.size());
    for (std::size_t i = 0; i < X.size(); ++i) {
      x.x[i] += a * mode(3 * i), x.y[i] += a * mode(3 * i + 1), x.z[i] += a * mode(3 * i + 2);
    }
    solver.set_state(x, v);
    std::vector<double> p;
    for (int n = 0; n < steps; ++n) {
      solver.advance();
      const NodeArrays& r = solver.positions();
      double proj = 0.0;
      for (std::size_t i = 0; i < X.size(); ++i)
        proj += (r.x[i] - X.x[i]) * mode(3 * i) + (r.y[i] - X.y[i]) * mode(3 * i + 1) +
                (r.z[i] - X.z[i]) * mode(3 * i + 2);
      p.push_back(proj);
    }
    return p;
  };
  {  // just below the limit: a cos(nφ)
    const double dt = 2.0 / omega * (1.0 - 1e-2);
    const double phi = std::acos(1.0 - 0.5 * lambda * dt * dt);
    const double a = 1e-6;
    const std::vector<double> p = amplitudes(a, dt, 2000);
    double worst = 0.0, peak = 0.0;
    for (std::size_t n = 0; n < p.size(); ++n) {
      worst = std::max(worst, std::abs(p[n] / a - std::cos(static_cast<double>(n + 1) * phi)));
      peak = std::max(peak, std::abs(p[n]) / a);
    }
    LBMLSM_REPORT("omega dt = %.4f (limit 2): 2000 steps, max |x_n/a| = %.8f, max |x_n/a - "
                  "cos(n phi)| = %.2e", omega * dt, peak, worst);
    EXPECT_LE(peak, 1.0 + 1e-4);
    EXPECT_LE(worst, 1e-4);
  }
  {  // just beyond: growth |μ| per step
    const double dt = 2.0 / omega * (1.0 + 1e-2);
    const double c = lambda * dt * dt - 2.0;  // −μ − 1/μ
    const double mu = 0.5 * (c + std::sqrt(c * c - 4.0));
    const double a = 1e-9;  // grows to 4e-5 in 40 steps: still linear
    const std::vector<double> p = amplitudes(a, dt, 40);
    const double rate = std::log(std::abs(p[39] / p[19])) / 20.0;
    LBMLSM_REPORT("omega dt = %.4f: amplitude x %.3g in 40 steps, growth per step %.6f, theory "
                  "%.6f", omega * dt, std::abs(p[39]) / a, std::exp(rate), mu);
    EXPECT_NEAR(rate, std::log(mu), 1e-4);
    EXPECT_GT(std::abs(p[39]) / a, 1e4);
  }
  {  // the automatic choice for one LBM step
    const StabilityReport r = check_stability(net, 0, 1.0);
    EXPECT_GE(r.omega_max, omega);
    EXPECT_LE(r.omega_max * r.lsm_time_step, kAutomaticOmegaDt);
    const double a = 1e-6;
    const std::vector<double> p = amplitudes(a, r.lsm_time_step, 2000);
    double peak = 0.0;
    for (const double x : p) peak = std::max(peak, std::abs(x) / a);
    LBMLSM_REPORT("automatic: %d substeps, omega_true dt = %.4f, max |x_n/a| = %.8f", r.substeps,
                  omega * r.lsm_time_step, peak);
    EXPECT_LE(peak, 1.0 + 1e-4);
  }
}

}  // namespace
}  // namespace lbmlsm::solid
