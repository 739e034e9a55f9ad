// Test 2: longitudinal sound speed c_s = √(3k/M) = √(6E/5ρ_s) (paper Sec. II C and III A).
//
// A laterally uniform displacement u_x(n) of the lattice planes x = n couples only neighbouring
// planes, through one {100} bond (x–x stiffness k) and four {110} bonds (k/2 each) per node:
// a 1D chain with spring 3k and mass M. For a slab of L planes with free x faces its lowest
// longitudinal mode is u_n = A cos(q(n + ½)), q = π/L, exactly, with the lattice dispersion
//     ω = 2√(3k/M) sin(q/2)  →  c_s q (1 − q²/24)  for q → 0.
// For L = 10 the discreteness lowers ω by 0.41 % below c_s q. The lateral faces of the slab are
// free and not in this 1D picture (Poisson effect); their disturbance travels inwards at ≤ c_s,
// so a 64 × 64 cross-section keeps the central column clean for ~ 32/c_s ≈ 12 time units,
// longer than the 1.25 periods (≈ 9.4) needed for the three zero crossings measured here.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "lbmlsm/solid/lattice_spring_solver.hpp"
#include "solid_test_support.hpp"

namespace lbmlsm::solid {
namespace {

TEST(SolidWaveSpeed, LongitudinalStandingWaveFrequency) {
  const int L = 10, W = 64;
  const double E = 67.5, rho = 11.25;  // paper values: k = 27, M = 11.25, c_s = √7.2
  SpringNetwork net(test::box_sites(L, W, W), Eigen::Vector3d::Zero(), E, rho);
  const double k = net.spring_constant(), M = net.node_mass();
  const double c_s = std::sqrt(3.0 * k / M);
  ASSERT_NEAR(c_s, std::sqrt(6.0 * E / (5.0 * rho)), 1e-12);
  const double q = std::numbers::pi / L;
  const double omega_lattice = 2.0 * c_s * std::sin(q / 2.0);
  const double omega_continuum = c_s * q;

  const double amplitude = 1e-4;  // linear regime
  NodeArrays x = net.reference_positions();
  for (std::size_t i = 0; i < x.size(); ++i) {
    x.x[i] += amplitude * std::cos(q * (net.sites()[i].x() + 0.5));
  }
  NodeArrays v;
  v.resize(x.size());

  // Central column: the 8 × 8 nodes nearest the slab axis in each end plane.
  std::vector<std::size_t> first, last;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const Eigen::Vector3i& s = net.sites()[i];
    if (std::abs(s.y() - (W - 1) / 2.0) < 4.0 && std::abs(s.z() - (W - 1) / 2.0) < 4.0) {
      if (s.x() == 0) first.push_back(i);
      if (s.x() == L - 1) last.push_back(i);
    }
  }
  ASSERT_EQ(first.size(), 64u);

  const double dt = 0.05;  // ω_max dt ≈ 0.27: Verlet's error on ω is (ωdt)²/24 ≈ 7e-5 here
  LatticeSpringSolver solver(std::move(net), 1, dt);
  solver.set_state(x, v);
  const NodeArrays& X = solver.network().reference_positions();
  auto signal = [&] {  // (u_x(0) − u_x(L−1)) / 2 averaged over the column
    double s = 0.0;
    for (std::size_t n = 0; n < first.size(); ++n) {
      s += (solver.positions().x[first[n]] - X.x[first[n]]) -
           (solver.positions().x[last[n]] - X.x[last[n]]);
    }
    return 0.5 * s / static_cast<double>(first.size());
  };

  std::vector<double> crossings;
  double previous = signal(), t = 0.0;
  while (crossings.size() < 3 && t < 14.0) {
    solver.advance();
    t += dt;
    const double now = signal();
    if ((previous > 0.0) != (now > 0.0)) {
      crossings.push_back(t - dt * now / (now - previous));  // linear interpolation
    }
    previous = now;
  }
  ASSERT_EQ(crossings.size(), 3u) << "standing wave did not oscillate";
  const double period = crossings[2] - crossings[0];
  const double omega = 2.0 * std::numbers::pi / period;
  LBMLSM_REPORT(
      "standing wave L=%d: omega = %.6f, lattice dispersion 2 c_s sin(q/2) = %.6f (rel %.2e), "
      "c_s q = %.6f (rel %.2e); measured c = omega/q = %.5f vs c_s = %.5f",
      L, omega, omega_lattice, omega / omega_lattice - 1.0, omega_continuum,
      omega / omega_continuum - 1.0, omega / q, c_s);
  // The lattice dispersion is exact for this mode; the residual is the zero-crossing
  // interpolation and Verlet phase error (≈ 1e-4).
  EXPECT_NEAR(omega / omega_lattice, 1.0, 2e-3);
  // Against the continuum c_s q: 0.41 % discreteness + the above, within the 1 % tolerance.
  EXPECT_NEAR(omega / omega_continuum, 1.0, 1e-2);
}

}  // namespace
}  // namespace lbmlsm::solid
