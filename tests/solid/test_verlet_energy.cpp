// Test 3: velocity Verlet, Eq. (11), conserves energy at a stable step and blows up beyond the
// stability limit ω_max Δt = 2.
//
// Theory (linear regime): for each normal mode of frequency ω Verlet exactly conserves the
// "shadow" energy H̃ = ½Mv² + ½Mω²u²(1 − (ωΔt)²/4); summed over modes,
//     H̃ = KE + PE − (Δt²/8) Σ_i |F_i|²/M,
// so the true energy KE + PE oscillates about a constant without drift, with relative
// excursions bounded by (ω_maxΔt)²/4 / (1 − (ω_maxΔt)²/4) (= 1/3 at ω_maxΔt = 1; much smaller
// when, as here, the high modes carry little energy). For ω_maxΔt > 2 the highest mode grows by
// a factor |λ| = (ωΔt)²/2 − 1 + √(((ωΔt)²/2 − 1)² − 1) per step (1.56 at ω_maxΔt = 2.05).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "lbmlsm/solid/lattice_spring_solver.hpp"
#include "solid_test_support.hpp"

namespace lbmlsm::solid {
namespace {

constexpr double kE = 67.5, kRho = 11.25;
// Measured max shadow-energy deviation at ω_maxΔt = 1.95 (StableJustBelowLimitUnstableJustAbove).
constexpr double kShadowDevAt195 = 8.5e-4;

SpringNetwork cube(int n) {
  return SpringNetwork(test::box_sites(n, n, n), Eigen::Vector3d::Zero(), kE, kRho);
}

double shadow_energy(const LatticeSpringSolver& s) {
  const NodeArrays& f = s.spring_forces();
  double f2 = 0.0;
  for (std::size_t i = 0; i < f.size(); ++i)
    f2 += f.x[i] * f.x[i] + f.y[i] * f.y[i] + f.z[i] * f.z[i];
  const double dt = s.time_step();
  return s.kinetic_energy() + s.elastic_energy() - dt * dt / 8.0 * f2 / s.network().node_mass();
}

TEST(SolidVerletEnergy, BoundedAtOmegaDtOne) {
  SpringNetwork net = cube(8);
  const double omega_max = std::sqrt(net.estimate_max_eigenvalue());
  const double dt = 1.0 / omega_max;  // ω_max Δt = 1
  LatticeSpringSolver solver(std::move(net), 1, dt);
  // Initial state: uniform radial expansion (strain 1e-3) plus a small random velocity field,
  // which puts energy into every mode including the highest.
  solver.apply_radial_strain(Eigen::Vector3d(3.5, 3.5, 3.5), 1e-3);
  NodeArrays v = test::perturbed(solver.velocities(), 1e-4, 7);
  solver.set_state(solver.positions(), v);

  const int steps = 20000;  // ≈ 20000/(2π) ≈ 3200 periods of the highest mode
  const int window = 2000;
  const double e0 = solver.kinetic_energy() + solver.elastic_energy();
  const double h0 = shadow_energy(solver);
  double max_dev = 0.0, max_shadow_dev = 0.0, first_mean = 0.0, last_mean = 0.0;
  for (int n = 1; n <= steps; ++n) {
    solver.advance();
    const double e = solver.kinetic_energy() + solver.elastic_energy();
    max_dev = std::max(max_dev, std::abs(e - e0) / e0);
    max_shadow_dev = std::max(max_shadow_dev, std::abs(shadow_energy(solver) - h0) / h0);
    if (n <= window) first_mean += e / window;
    if (n > steps - window) last_mean += e / window;
  }
  const double drift = std::abs(last_mean - first_mean) / e0;
  LBMLSM_REPORT(
      "Verlet omega_max*dt = 1 on 8^3 cube, %d steps: drift of %d-step mean energy %.3e, max "
      "|E-E0|/E0 %.3e, max shadow-energy deviation %.3e",
      steps, window, drift, max_dev, max_shadow_dev);
  EXPECT_LT(drift, 1e-4);         // no secular drift
  EXPECT_LT(max_dev, 1.0 / 3.0);  // the rigorous linear bound above
  // Shadow energy: exact in the linear limit; the residual is the geometric nonlinearity,
  // O(strain · (ω_maxΔt)²/8) ~ 1e-4 relative at strain 1e-3.
  EXPECT_LT(max_shadow_dev, 1e-3);
}

// Max over `steps` steps of (KE + PE)/E0 and of the relative shadow-energy deviation, or
// infinity once the energy is not finite.
struct EnergyRun {
  double max_ratio = 1.0;
  double max_shadow_dev = 0.0;
};
EnergyRun energy_run(double omega_dt, int steps) {
  SpringNetwork net = cube(8);
  const double omega_max = std::sqrt(net.estimate_max_eigenvalue());
  LatticeSpringSolver solver(std::move(net), 1, omega_dt / omega_max);
  solver.apply_radial_strain(Eigen::Vector3d(3.5, 3.5, 3.5), 1e-3);
  // Random velocities seed every mode, in particular the highest one.
  solver.set_state(solver.positions(), test::perturbed(solver.velocities(), 1e-4, 5));
  const double e0 = solver.kinetic_energy() + solver.elastic_energy();
  const double h0 = shadow_energy(solver);
  EnergyRun run;
  for (int n = 0; n < steps; ++n) {
    solver.advance();
    const double e = solver.kinetic_energy() + solver.elastic_energy();
    if (!std::isfinite(e)) return {INFINITY, INFINITY};
    run.max_ratio = std::max(run.max_ratio, e / e0);
    run.max_shadow_dev = std::max(run.max_shadow_dev, std::abs(shadow_energy(solver) - h0) / h0);
  }
  return run;
}

TEST(SolidVerletEnergy, StableJustBelowLimitUnstableJustAbove) {
  // ω_max here is the Lanczos value, which converges to the true maximum from below (to ~1e-6
  // for 1536 degrees of freedom), so ω_trueΔt ≥ 2.05 in the unstable run.
  const EnergyRun below = energy_run(1.95, 3000);
  const EnergyRun above = energy_run(2.05, 3000);
  LBMLSM_REPORT("over 3000 steps at omega_max*dt = 1.95: max E/E0 %.9f, max shadow-energy "
                "deviation %.3e; at 2.05: max E/E0 %.3e",
                below.max_ratio, below.max_shadow_dev, above.max_ratio);
  // Stable: the shadow energy H̃ is the invariant (E itself may swing between H̃ and
  // H̃/(1 − x) mode by mode, x = (ωΔt)²/4 up to 0.95, see the dimer test below for the exact
  // law). Its residual is the geometric nonlinearity, O(strain · x) at strain 1e-3; measured
  // above, tolerance 3x. A growing (unstable) mode would break it at once.
  EXPECT_LT(below.max_shadow_dev, 3.0 * kShadowDevAt195);
  // The initial strain puts most of the energy into PE of the slow modes, where E is at its
  // maximum H̃/(1 − x_m) ≈ E0 (x_m ≪ 1), and E ≤ H̃ + Σ x_m H̃_m/(1 − x_m): E/E0 stays 1 to the
  // shadow-energy residual.
  EXPECT_LT(below.max_ratio, 1.0 + 3.0 * kShadowDevAt195);
  EXPECT_GT(above.max_ratio, 1e6);  // blown up
}

// The exact law on a harmonic oscillator: a dimer (two nodes, one {100} spring) stretched along
// its axis is exactly linear (|r| − r0 = stretch s), with ω² = 2k/M (reduced mass M/2), k = 2E/5,
// M = ρ_s computed here from the paper. Velocity Verlet from rest at s = A gives
// s_n = A cos(ω̃ n Δt) with sin(ω̃Δt/2) = ωΔt/2, and conserves H̃ = KE + PE(1 − x),
// x = (ωΔt)²/4, so
//     E_n / E_0 = 1 − x + x cos²(ω̃ n Δt)      (E swings between E_0 and (1 − x) E_0).
// Above ωΔt = 2 the recurrence s_{n+1} = (2 − (ωΔt)²) s_n − s_{n−1} has the real root
// λ = −[(ωΔt)²/2 − 1 + √(((ωΔt)²/2 − 1)² − 1)], |λ| = 1.5625 at 2.05: s_{n+1}/s_n → λ.
TEST(SolidVerletEnergy, HarmonicDimerFollowsTheModifiedEnergyAndBlowsUpAboveTwo) {
  const std::vector<Eigen::Vector3i> sites = {{0, 0, 0}, {1, 0, 0}};
  const double omega = std::sqrt(2.0 * (2.0 * kE / 5.0) / kRho);
  const double A = 0.1;
  // (ωΔt = 1 would give ω̃Δt = π/3, a 6-step cycle that never samples the minimum.)
  for (double w : {0.5, 0.9, 1.95, 1.999}) {
    const double dt = w / omega;
    LatticeSpringSolver solver(SpringNetwork(sites, Eigen::Vector3d::Zero(), kE, kRho), 1, dt);
    NodeArrays x = solver.positions();
    x.x[0] -= 0.5 * A;
    x.x[1] += 0.5 * A;
    solver.set_state(x, solver.velocities());
    const double e0 = solver.kinetic_energy() + solver.elastic_energy();
    const double xw = w * w / 4.0;
    const double wt = 2.0 * std::asin(0.5 * w);  // ω̃Δt
    double worst = 0.0, min_ratio = 1.0;
    for (int n = 1; n <= 2000; ++n) {
      solver.advance();
      const double ratio = (solver.kinetic_energy() + solver.elastic_energy()) / e0;
      const double c = std::cos(wt * n);
      worst = std::max(worst, std::abs(ratio - (1.0 - xw + xw * c * c)));
      min_ratio = std::min(min_ratio, ratio);
    }
    LBMLSM_REPORT("dimer omega*dt = %.3f: min E/E0 over 2000 steps %.9f (1 - (omega dt)^2/4 = "
                  "%.9f), max |E/E0 - law| %.2e",
                  w, min_ratio, 1.0 - xw, worst);
    // Round-off only (phase error ~ n × 1e-16, amplified near ωΔt = 2; measured ≤ 8e-12).
    EXPECT_LT(worst, 5e-11) << w;
    // Sampled minimum over 2000 steps: within 1e-6 of 1 − x (measured ≤ 3.3e-7).
    EXPECT_NEAR(min_ratio, 1.0 - xw, 1e-6) << w;
  }
  // Unstable: growth factor per step from a tiny stretch (so that s stays ≪ 1 for 40 steps).
  const double w = 2.05;
  LatticeSpringSolver solver(SpringNetwork(sites, Eigen::Vector3d::Zero(), kE, kRho), 1,
                             w / omega);
  NodeArrays x = solver.positions();
  x.x[1] += 1e-9;
  solver.set_state(x, solver.velocities());
  const double b = w * w / 2.0 - 1.0;
  const double lambda = -(b + std::sqrt(b * b - 1.0));
  double previous = 1e-9, growth = 0.0;
  for (int n = 1; n <= 40; ++n) {
    solver.advance();
    const double s = solver.positions().x[1] - solver.positions().x[0] - 1.0;
    growth = s / previous;
    previous = s;
  }
  LBMLSM_REPORT("dimer omega*dt = 2.05: s_40/s_39 = %.12f, theory lambda = %.12f", growth,
                lambda);
  // After 40 steps the decaying root's share is (1/λ²)^40 ~ 1e-15; round-off in s ~ 1e-16/s.
  EXPECT_NEAR(growth, lambda, 1e-10);
}

}  // namespace
}  // namespace lbmlsm::solid
