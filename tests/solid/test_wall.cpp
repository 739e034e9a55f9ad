// The walls of paper Sec. III B–C (Eqs. 18–19) on the lattice spring shell:
//  1. the wall force is −dU/dx (central finite differences of an independent potential) on both
//     sides of every switch (HARD cutoff; ADHESIVE r_x,c, the v_x sign and the tail cut), and the
//     documented curvatures 57.1 and 456 ε/σ²;
//  2. an empty shell (R = 10, h = 4, v0 = 0.02) on the HARD wall conserves kinetic + elastic +
//     wall energy within the velocity-Verlet bound, reverses, and leaves slower than v0, the
//     lost translational energy being the ringing energy;
//  3. the ADHESIVE wall binds a slow shell (ε = 1) and releases a weakly attracted one (ε = 0.02);
//  4. the adaptive substeps keep the stiffest paper case (ε = 1, σ = 0.8) stable with its energy
//     non-increasing (the switch only dissipates), and the guard fires when substeps = 1;
//  5. the fused kernel with a wall equals the textbook Verlet to round-off, is bit-identical for
//     1 and 2 threads, and a restart from the checkpointed state continues bit for bit.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/solid/lattice_spring_solver.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "lbmlsm/solid/time_step_stability.hpp"
#include "lbmlsm/solid/wall_force.hpp"
#include "solid_test_support.hpp"

namespace lbmlsm::solid {
namespace {

using Kind = WallForce::Kind;

// ---- 1. forces = −dU/dx ------------------------------------------------------------------

// The potentials written out independently of WallForce (paper Eqs. 18 and 19).
double hard_potential(double rx, double rw, double sigma, double eps) {
  return eps * sigma * std::exp(-(rx - rw) / sigma);
}
double lj_potential(double rx, double rw, double sigma, double eps) {
  const double s = sigma / (rx - rw);
  return 4.0 * eps * (std::pow(s, 12) - std::pow(s, 6));
}

// Central difference -(U(x+h) - U(x-h))/2h at h = 1e-5: truncation h^2 |U'''|/6, with
// |U'''| <~ 2e3 (|F| + eps/sigma) for the points below (d >= 0.5 sigma; |U'''|/|F| ~ 14*15/d^2
// for the r^-12 core), i.e. <~ 4e-8 (|F| + eps/sigma); round-off ~ 1e-16 |U|/h (and x ~ -58
// adds 1e-14 |U'|/h) <~ 1e-9 (|F| + eps/sigma). Tolerance 1e-6 (|F| + eps/sigma).
template <class U>
double minus_derivative(U&& u, double x) {
  const double h = 1e-5;
  return -(u(x + h) - u(x - h)) / (2.0 * h);
}

TEST(SolidWall, HardForceIsMinusGradientOnBothSidesOfTheCutoff) {
  const double rw = -58, sigma = 0.2, eps = 1.0, cutoff = -56;  // the paper's hard wall
  const WallForce wall(Kind::kHard, rw, sigma, eps, cutoff);
  const auto u = [&](double x) { return hard_potential(x, rw, sigma, eps); };
  for (double x : {-58.5, -58.0, -57.9, -57.5, -57.0, -56.5, -56.0 - 1e-3}) {
    const double f = wall.force(x, -0.02);
    EXPECT_NEAR(f, minus_derivative(u, x), 1e-6 * (std::abs(f) + eps / sigma)) << "r_x = " << x;
    EXPECT_EQ(f, wall.force(x, +0.02)) << "Eq. (18) does not depend on the velocity";
    // The wall's own energy is the same potential shifted to 0 at the cutoff, and U'' = F/σ.
    EXPECT_NEAR(wall.energy(x), u(x) - u(cutoff), 1e-15);
    EXPECT_NEAR(wall.curvature(x), f / sigma, 1e-12 * f / sigma);
  }
  // Above the cutoff: no force, no energy; the force jumps by e^-10 there (documented).
  for (double x : {-56.0, -56.0 + 1e-3, -50.0}) {
    EXPECT_EQ(wall.force(x, -0.02), 0.0);
    EXPECT_EQ(wall.energy(x), 0.0);
  }
  EXPECT_NEAR(wall.force(std::nextafter(cutoff, -100.0), 0.0), std::exp(-10.0), 1e-15);
  EXPECT_NEAR(wall.energy(std::nextafter(cutoff, -100.0)), 0.0, 1e-18);  // continuous
}

TEST(SolidWall, AdhesiveForceIsMinusGradientAcrossEverySwitch) {
  const double rw = -58, sigma = 0.8, eps = 1.0;
  const double rc = rw + std::pow(2.0, 1.0 / 6.0) * sigma;  // ≈ -57.102
  for (double cutoff : {rw + 2.5 * sigma, std::numeric_limits<double>::infinity()}) {
    const WallForce wall(Kind::kAdhesive, rw, sigma, eps, cutoff);
    EXPECT_DOUBLE_EQ(wall.contact_limit(), rc);
    const auto u = [&](double x) { return lj_potential(x, rw, sigma, eps); };
    // Inside the repulsive range: the LJ force whatever the velocity, W = U + ε.
    for (double x : {rw + 0.5 * sigma, rw + 0.8 * sigma, rw + sigma, rc - 1e-3}) {
      for (double v : {-0.02, 0.0, 0.02}) {
        const double f = wall.force(x, v);
        EXPECT_GT(f, 0.0) << "repulsive below r_x,c (the equation, not the sentence after it)";
        EXPECT_NEAR(f, minus_derivative(u, x), 1e-6 * (f + eps / sigma)) << x << " " << v;
      }
      EXPECT_NEAR(wall.energy(x), u(x) + eps, 1e-12 * std::max(1.0, u(x)));
      const double fd_curvature = -(wall.force(x + 1e-5, 0) - wall.force(x - 1e-5, 0)) / 2e-5;
      EXPECT_NEAR(wall.curvature(x), fd_curvature, 1e-6 * (std::abs(fd_curvature) + eps / (sigma * sigma)));
    }
    // Outside: attractive for a node moving away (v_x > 0), zero moving towards the wall (and at
    // rest: "moving away" is v_x > 0 strictly); W = 0.
    for (double x : {rc + 1e-3, rw + 1.5 * sigma, rw + 2.4 * sigma}) {
      const double f = wall.force(x, 0.02);
      EXPECT_LT(f, 0.0);
      EXPECT_NEAR(f, minus_derivative(u, x), 1e-6 * (std::abs(f) + eps / sigma));
      EXPECT_EQ(wall.force(x, -0.02), 0.0);
      EXPECT_EQ(wall.force(x, 0.0), 0.0);
      EXPECT_EQ(wall.energy(x), 0.0);
    }
    // The tail cut: beyond 2.5σ nothing, or the uncut tail.
    const double beyond = rw + 2.6 * sigma;
    if (std::isfinite(cutoff)) {
      EXPECT_EQ(wall.force(beyond, 0.02), 0.0);
      // The force jump at the cut: |F(2.5σ)| = 0.039 ε/σ (documented in wall_force.hpp).
      EXPECT_NEAR(wall.force(std::nextafter(cutoff, rw), 0.02), -0.0390 * eps / sigma, 5e-4);
    } else {
      EXPECT_NEAR(wall.force(beyond, 0.02), minus_derivative(u, beyond), 1e-6 * eps / sigma);
    }
  }
  // The stiffness figures of the issue: U'' = 57.1 ε/σ² at the minimum, 456 ε/σ² at d = σ.
  const WallForce wall(Kind::kAdhesive, rw, sigma, eps, rw + 2.5 * sigma);
  EXPECT_NEAR(wall.curvature(rc) * sigma * sigma, 72.0 / std::pow(2.0, 1.0 / 3.0), 1e-9);
  EXPECT_NEAR(wall.curvature(rw + sigma) * sigma * sigma, 456.0, 1e-9);
}

TEST(SolidWall, AttractionOverOneStepIsTheContinuousTimeSolution) {
  // Eq. (19) outside r_x,c for a node moving away, integrated exactly over one step of a node
  // with constant other force G: v' = (G + F)/M while v > 0, v' = G/M after (force off).
  const double rw = -58, sigma = 0.8, eps = 1.0, m = 11.25, dt = 0.25, stop = m / dt;
  const WallForce wall(Kind::kAdhesive, rw, sigma, eps, rw + 2.5 * sigma);
  const double x = rw + 1.3 * sigma;  // near the strongest attraction
  const double f = wall.force(x, 0.01);
  ASSERT_LT(f, -2.0);
  // Oracle: the impulse J that takes v_x from v to its value after Δt, minus the other force's.
  // Integrated in small substeps of the exact piecewise law (oracle independent of the closed
  // form): the force is F while v > 0 or (v = 0 and G > |F|... the sliding rule: at v = 0 the
  // node stays at rest if 0 < G <= |F|).
  const auto exact_impulse = [&](double v, double g) {
    const int k = 200000;
    const double h = dt / k;
    double u = v;
    for (int n = 0; n < k; ++n) {
      double a;
      if (u > 0.0) {
        a = (g + f) / m;
      } else if (u == 0.0 && g > 0.0) {
        a = g + f > 0.0 ? (g + f) / m : 0.0;  // sliding: stuck
      } else {
        a = g / m;
      }
      const double next = u + a * h;
      u = (u > 0.0 && next < 0.0 && g > 0.0) || (u < 0.0 && next > 0.0 && g + f <= 0.0) ? 0.0
                                                                                        : next;
    }
    return m * (u - v) - g * dt;
  };
  for (double v : {0.5, 0.05, 0.01, 0.001, 0.0, -0.001, -0.01}) {
    for (double g : {1.0, 0.1, -0.5, -5.0}) {
      const double j = wall.force(x, v, g, stop) * dt;
      // The oracle's own error: one substep h = Δt/2e5 of the switching time, times |F| + G.
      EXPECT_NEAR(j, exact_impulse(v, g), 1e-5 * dt * (std::abs(f) + std::abs(g)))
          << "v = " << v << ", G = " << g;
      EXPECT_GE(j, f * dt - 1e-15) << "never more than the attraction itself";
    }
  }
  // Towards the wall and not turned round within the step, or inside the repulsive range: the
  // plain law.
  EXPECT_EQ(wall.force(x, -0.01, -1.0, stop), 0.0);
  EXPECT_EQ(wall.force(x, -0.5, 1.0, stop), 0.0);
  EXPECT_EQ(wall.force(rw + sigma, 0.01, -5.0, stop), wall.force(rw + sigma, 0.01));
}

TEST(SolidWall, RefusesBadParameters) {
  EXPECT_THROW(WallForce(Kind::kHard, -58, 0.0, 1, -56), Error);
  EXPECT_THROW(WallForce(Kind::kHard, -58, 0.2, 0.0, -56), Error);
  EXPECT_THROW(WallForce(Kind::kHard, -58, 0.2, 1, -58), Error);  // cutoff must exceed r_x,w
  EXPECT_THROW(WallForce(Kind::kAdhesive, -58, 0.8, -1, -56), Error);
  EXPECT_THROW(WallForce(Kind::kAdhesive, -58, 0.8, 1, -57.2), Error);  // cuts the core
  EXPECT_NO_THROW(WallForce(Kind::kAdhesive, -58, 0.8, 0, -56));
}

// ---- 2.–5. the shell on a wall -------------------------------------------------------------

constexpr double kRho = 11.25, kV0 = 0.02;
constexpr double kRadius = 10, kThickness = 4;  // outer surface at x = −12
constexpr double kWall = -15;                   // the paper's gap of 3 Δx to the outer surface

// The solver of a shell (E, ρ_s = 11.25) centred at 0, moving at −v0 towards `wall`.
LatticeSpringSolver impact_solver(double young, const WallForce& wall, int substeps = 0,
                                  bool sorted = true) {
  auto sites = spherical_shell_sites(kRadius, kThickness);
  if (!sorted) std::reverse(sites.begin(), sites.end());  // textbook (unfused) kernel
  SpringNetwork net(sites, Eigen::Vector3d::Zero(), young, kRho);
  const StabilityReport r = check_stability(net, substeps, 1.0);
  LatticeSpringSolver s(std::move(net), r.substeps, 1.0);
  s.set_uniform_velocity(Eigen::Vector3d(-kV0, 0, 0));
  s.set_wall(wall, r.omega_max, substeps == 0);
  return s;
}

double total_energy(const LatticeSpringSolver& s) {
  const SolidObservables o = s.observables(Eigen::Vector3d::Zero());
  return o.kinetic_energy + o.elastic_energy + o.wall_energy;
}

// (Δt²/8) Σ_i |F_i|²/M with F = spring + wall force: the difference between the energy and
// velocity Verlet's shadow energy (exact for a harmonic system, test_verlet_energy.cpp), i.e.
// the size of Verlet's O(Δt²) energy excursion at this state.
double verlet_excursion(const LatticeSpringSolver& s) {
  const NodeArrays& f = s.spring_forces();
  const std::vector<double>& w = s.wall_forces();
  double f2 = 0.0;
  for (std::size_t i = 0; i < f.size(); ++i)
    f2 += (f.x[i] + w[i]) * (f.x[i] + w[i]) + f.y[i] * f.y[i] + f.z[i] * f.z[i];
  return s.time_step() * s.time_step() / 8.0 * f2 / s.network().node_mass();
}

struct ImpactRun {
  double e0 = 0, max_energy_gain = 0, max_energy_dev = 0, max_excursion = 0;
  double v_end = 0, x_end = 0, e_end = 0, ringing_end = 0;
  long long contact_end = 0, max_contact = 0;
  long long ever_in_range = 0;  // nodes that were below contact_limit() at some step
  double max_node_speed_x = 0;  // max |v_x| of any node at any step
  int max_substeps = 0;
};

ImpactRun run_impact(LatticeSpringSolver& s, int steps) {
  ImpactRun r;
  r.e0 = total_energy(s);
  const double total_mass = s.network().node_mass() * static_cast<double>(s.network().node_count());
  std::vector<char> in_range(s.network().node_count(), 0);
  for (int n = 0; n < steps; ++n) {
    s.advance();
    for (std::size_t i = 0; i < in_range.size(); ++i) {
      if (s.wall()->in_contact(s.positions().x[i]) && !in_range[i]) {
        in_range[i] = 1;
        ++r.ever_in_range;
      }
      r.max_node_speed_x = std::max(r.max_node_speed_x, std::abs(s.velocities().x[i]));
    }
    const SolidObservables o = s.observables(Eigen::Vector3d::Zero());
    const double e = o.kinetic_energy + o.elastic_energy + o.wall_energy;
    r.max_energy_gain = std::max(r.max_energy_gain, e - r.e0);
    r.max_energy_dev = std::max(r.max_energy_dev, std::abs(e - r.e0));
    r.max_excursion = std::max(r.max_excursion, verlet_excursion(s));
    r.max_contact = std::max(r.max_contact, o.contact_nodes);
    r.max_substeps = std::max(r.max_substeps, o.substeps);
    r.v_end = o.mean_velocity.x();
    r.x_end = o.center_of_mass.x();
    r.contact_end = o.contact_nodes;
    r.e_end = e;
    // Energy not in the translation of the centre of mass: the shell's ringing.
    r.ringing_end = e - 0.5 * total_mass * o.mean_velocity.squaredNorm();
  }
  return r;
}

TEST(SolidWall, EmptyShellReboundsFromTheHardWallSlowerThanV0ConservingEnergy) {
  // Paper Fig. 8 at small scale: E = 25/16, σ = 0.2, cutoff 2 Δx above the wall.
  const WallForce wall(Kind::kHard, kWall, 0.2, 1.0, kWall + 2.0);
  LatticeSpringSolver s = impact_solver(25.0 / 16.0, wall);
  const ImpactRun r = run_impact(s, 700);
  // Energy bound: Verlet's excursion (Δt²/8)Σ|F|²/M (F = 0 at t = 0, so E(0) is on the shadow
  // energy) taken twice for the non-harmonic wall, plus the cutoff jump: each node that came
  // within the cutoff crosses it twice (in, out), each time mis-assigning at most the jump
  // e^-10 times its move in one step, max |v_x| Δt.
  const double jump = 2.0 * static_cast<double>(r.ever_in_range) * std::exp(-10.0) *
                      r.max_node_speed_x * s.time_step();
  const double bound = 2.0 * r.max_excursion + jump;
  LBMLSM_REPORT(
      "hard wall, R = 10, h = 4, v0 = 0.02: E0 = %.6f, max |E - E0| = %.3e (bound %.3e: Verlet "
      "%.3e, cutoff jump %.3e), v_end/v0 = %.4f, ringing energy %.4f, max contact nodes %lld, "
      "max substeps %d",
      r.e0, r.max_energy_dev, bound, r.max_excursion, jump, r.v_end / kV0, r.ringing_end,
      r.max_contact, r.max_substeps);
  EXPECT_LT(r.max_energy_dev, bound);
  EXPECT_GT(r.max_contact, 0);
  EXPECT_EQ(r.contact_end, 0) << "the shell has left the wall";
  EXPECT_GT(r.v_end, 0.5 * kV0) << "the mean velocity reversed (a rebound, not a stop)";
  EXPECT_LT(r.v_end, kV0 * (1.0 - 1e-3)) << "slower than v0: energy went into ringing";
  // The translational energy lost is the ringing energy (energy balance, same bound).
  const double total_mass = kRho * static_cast<double>(s.network().node_count());
  EXPECT_NEAR(0.5 * total_mass * (kV0 * kV0 - r.v_end * r.v_end), r.ringing_end, bound);
}

TEST(SolidWall, AdhesiveWallBindsAStronglyAttractedShellAndReleasesAWeaklyAttractedOne) {
  // E = 25/4 (paper Sec. III C), σ = 0.8, tail cut at 2.5σ. Energy estimate: the shell brings
  // KE = ½ N M v0² = 11.3; about 70 nodes come into contact (measured max_contact), each of
  // which must be given ≈ ε to leave. ε = 1: ≈ 70 ≫ 11.3 → bound; ε = 0.02: ≈ 1.4 ≪ 11.3 →
  // released (with most of its speed).
  const double sigma = 0.8;
  {
    const WallForce wall(Kind::kAdhesive, kWall, sigma, 1.0, kWall + 2.5 * sigma);
    LatticeSpringSolver s = impact_solver(25.0 / 4.0, wall);
    const ImpactRun r = run_impact(s, 1200);
    LBMLSM_REPORT("adhesive eps = 1: x_com end %.3f, v end %.5f, contact end %lld (max %lld), "
                  "E0 %.4f -> %.4f, max substeps %d",
                  r.x_end, r.v_end, r.contact_end, r.max_contact, r.e0, r.e_end, r.max_substeps);
    EXPECT_GT(r.contact_end, 0) << "still stuck to the wall";
    EXPECT_LT(r.x_end, -2.0) << "the centre stays near the wall (it reached it at x ≈ -3)";
    EXPECT_LT(r.e_end, 0.2 * r.e0) << "most of the energy went into the adhesion loss";
  }
  {
    const WallForce wall(Kind::kAdhesive, kWall, sigma, 0.02, kWall + 2.5 * sigma);
    LatticeSpringSolver s = impact_solver(25.0 / 4.0, wall);
    const ImpactRun r = run_impact(s, 900);
    LBMLSM_REPORT("adhesive eps = 0.02: x_com end %.3f, v end/v0 %.4f, contact end %lld (max "
                  "%lld), E0 %.4f -> %.4f",
                  r.x_end, r.v_end / kV0, r.contact_end, r.max_contact, r.e0, r.e_end);
    EXPECT_EQ(r.contact_end, 0) << "released";
    EXPECT_GT(r.v_end, 0.5 * kV0);
    EXPECT_LT(r.e_end, r.e0) << "the adhesion took some energy";
  }
}

TEST(SolidWall, AdaptiveSubstepsKeepTheStiffestPaperCaseStableAndTheGuardFiresAtOne) {
  // ε = 1, σ = 0.8, E = 25/4: U''/M reaches 63 at d = σ (ω ≈ 8), far past one step per
  // coupling step. The switch of Eq. (19) only removes energy (its attraction acts on nodes
  // moving away), and the solver applies it as the continuous-time solution over each step
  // (WallForce::force with `other`), so kinetic + elastic + W may not grow by more than
  // Verlet's excursion, taken twice as for the hard wall. (Without the step-consistent switch,
  // nodes stuck outside r_x,c chatter around v_x = 0 and gain energy: +1 % of E0 here.)
  const WallForce wall(Kind::kAdhesive, kWall, 0.8, 1.0, kWall + 2.0);
  {
    LatticeSpringSolver s = impact_solver(25.0 / 4.0, wall);
    const ImpactRun r = run_impact(s, 400);
    LBMLSM_REPORT("stiffest case: max substeps %d (springs alone: 2), max energy gain %.3e "
                  "(bound %.3e), E0 %.4f -> %.4f",
                  r.max_substeps, r.max_energy_gain, 2.0 * r.max_excursion, r.e0, r.e_end);
    EXPECT_GT(r.max_substeps, 2) << "the wall's stiffness raised the substeps";
    EXPECT_LT(r.max_energy_gain, 2.0 * r.max_excursion);
    EXPECT_LT(r.e_end, r.e0) << "net, the adhesion dissipates";
  }
  {
    LatticeSpringSolver s = impact_solver(25.0 / 4.0, wall, /*substeps=*/1);
    std::string message;
    int steps = 0;
    try {
      for (; steps < 400; ++steps) s.advance();
    } catch (const Error& e) {
      message = e.what();
    }
    LBMLSM_REPORT("substeps = 1: guard after %d steps: %s", steps, message.c_str());
    ASSERT_FALSE(message.empty()) << "the guard must stop the run";
    EXPECT_NE(message.find("node "), std::string::npos);
    EXPECT_NE(message.find("ADHESIVE wall at r_x,w = -15"), std::string::npos);
    EXPECT_NE(message.find("shell { substeps: "), std::string::npos);
    EXPECT_LT(steps, 300) << "stopped at the first unstable step, during the first contact";
  }
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

TEST(SolidWall, FusedKernelMatchesTextbookVerletAndIsThreadAndRestartExact) {
  const WallForce wall(Kind::kAdhesive, kWall, 0.8, 1.0, kWall + 2.0);
  // Start just before contact so the 40 compared steps are all in contact.
  const auto prepared = [&](bool sorted) {
    LatticeSpringSolver s = impact_solver(25.0 / 4.0, wall, 3, sorted);
    NodeArrays x = s.positions();
    for (double& xi : x.x) xi -= 2.9;  // leftmost nodes -11 -> -13.9: d = 1.1, r_x,c in 10 steps
    s.set_state(x, s.velocities());
    return s;
  };
  const int default_threads = omp_get_max_threads();
  omp_set_num_threads(1);
  LatticeSpringSolver reference = prepared(true);
  for (int n = 0; n < 40; ++n) reference.advance();
  // Textbook Verlet (reversed node order: the unfused reference kernel): the same to round-off.
  LatticeSpringSolver textbook = prepared(false);
  for (int n = 0; n < 40; ++n) textbook.advance();
  const std::size_t nn = reference.network().node_count();
  double dr = 0.0;
  for (std::size_t i = 0; i < nn; ++i)
    dr = std::max(dr, std::abs(reference.positions().x[i] - textbook.positions().x[nn - 1 - i]));
  LBMLSM_REPORT("wall: fused vs textbook Verlet after 120 LSM steps in contact: max |dx| = %.2e",
                dr);
  // Summation order differs (round-off 1e-16 relative per force), amplified by at most the
  // contact's stiffness over 120 steps: 1e-11 leaves orders of magnitude of margin over
  // the measured value, and a misplaced wall term (wrong velocity, missing kick) is O(1e-4).
  EXPECT_LT(dr, 1e-11);
  EXPECT_GT(reference.observables(Eigen::Vector3d::Zero()).contact_nodes, 0);

  // Two threads: bit for bit.
  omp_set_num_threads(2);
  LatticeSpringSolver two = prepared(true);
  for (int n = 0; n < 40; ++n) two.advance();
  EXPECT_TRUE(same_bits(two.positions().x, reference.positions().x) &&
              same_bits(two.velocities().x, reference.velocities().x) &&
              same_bits(two.wall_forces(), reference.wall_forces()));
  omp_set_num_threads(default_threads);

  // Restart after 20 steps from the checkpointed state (solid_process.cpp writes exactly these).
  LatticeSpringSolver first = prepared(true);
  for (int n = 0; n < 20; ++n) first.advance();
  LatticeSpringSolver restarted = prepared(true);
  restarted.restore_state(first.positions(), first.velocities(), first.external_forces(),
                          first.lsm_steps());
  restarted.restore_wall_forces(first.wall_forces(), 20);
  for (int n = 0; n < 20; ++n) restarted.advance();
  EXPECT_TRUE(same_bits(restarted.positions().x, reference.positions().x) &&
              same_bits(restarted.velocities().x, reference.velocities().x) &&
              same_bits(restarted.wall_forces(), reference.wall_forces()));
}

TEST(SolidWall, AdaptiveRestartRecomputesTheSameSubsteps) {
  const WallForce wall(Kind::kAdhesive, kWall, 0.8, 1.0, kWall + 2.0);
  LatticeSpringSolver a = impact_solver(25.0 / 4.0, wall);
  for (int n = 0; n < 160; ++n) a.advance();  // in contact: substeps above the springs' 2
  LatticeSpringSolver b = impact_solver(25.0 / 4.0, wall);
  b.restore_state(a.positions(), a.velocities(), a.external_forces(), a.lsm_steps());
  b.restore_wall_forces(a.wall_forces(), 160);
  for (int n = 0; n < 20; ++n) {
    a.advance();
    b.advance();
    ASSERT_EQ(a.substeps(), b.substeps());
  }
  EXPECT_GT(a.substeps(), 2);
  EXPECT_TRUE(same_bits(a.positions().x, b.positions().x) &&
              same_bits(a.velocities().x, b.velocities().x));
  EXPECT_EQ(a.time(), b.time());
}

}  // namespace
}  // namespace lbmlsm::solid
