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

// Returns max over `steps` steps of (KE + PE)/E0, or infinity once it is not finite.
double max_energy_ratio(double omega_dt, int steps) {
  SpringNetwork net = cube(8);
  const double omega_max = std::sqrt(net.estimate_max_eigenvalue());
  LatticeSpringSolver solver(std::move(net), 1, omega_dt / omega_max);
  solver.apply_radial_strain(Eigen::Vector3d(3.5, 3.5, 3.5), 1e-3);
  // Random velocities seed every mode, in particular the highest one.
  solver.set_state(solver.positions(), test::perturbed(solver.velocities(), 1e-4, 5));
  const double e0 = solver.kinetic_energy() + solver.elastic_energy();
  double max_ratio = 1.0;
  for (int n = 0; n < steps; ++n) {
    solver.advance();
    const double e = solver.kinetic_energy() + solver.elastic_energy();
    if (!std::isfinite(e)) return INFINITY;
    max_ratio = std::max(max_ratio, e / e0);
  }
  return max_ratio;
}

TEST(SolidVerletEnergy, StableJustBelowLimitUnstableJustAbove) {
  // ω_max here is the Lanczos value, which converges to the true maximum from below (to ~1e-6
  // for 1536 degrees of freedom), so ω_trueΔt ≥ 2.05 in the unstable run.
  const double below = max_energy_ratio(1.95, 3000);
  const double above = max_energy_ratio(2.05, 3000);
  LBMLSM_REPORT("max E/E0 over 3000 steps: %.6f at omega_max*dt = 1.95, %.3e at 2.05", below,
                above);
  // Stable: H̃ ≤ E and E ≤ H̃/(1 − x) with x = (ω_maxΔt)²/4 = 0.9506, and H̃ is conserved,
  // so E/E0 ≤ 1/(1 − x) = 20.2 (linear regime).
  EXPECT_LT(below, 20.2);
  EXPECT_GT(above, 1e6);  // blown up
}

}  // namespace
}  // namespace lbmlsm::solid
