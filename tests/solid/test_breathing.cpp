// Test 8: free breathing of a small shell in vacuo (paper Sec. III A, Eq. (17)).
//
// The oracle is the normal-mode theory of this discrete shell, not the continuum. For R = 12,
// h = 4, E = 67.5, rho_s = 11.25 Lamb's continuum omega0 = (1/R) sqrt(2E/(rho_s(1 - nu))) = 1/3
// (T0 = 6 pi = 18.85) and B23 at h/R = 1/3 is 0.74 % higher (omega = 0.3357895 from
// lbmlsm::analysis::vacuo_breathing_frequencies), but the lattice shell is softer than both by
// ~6 % because of its under-coordinated staircase surface nodes (docs/validation.md, Fig. 3:
// -6.8 % at h = 4, R = 50). That deficit has no closed form, so it is computed here exactly:
//
// In the linear regime the state evolves in the normal modes of D = K/M, and the initial
// uniform radial strain u0_i = eps X_i (X relative to the centre) and the observable (mean
// radial displacement, linearised: (1/N) sum r^_i.u_i) are both invariant under the 48
// operations of the cube group O_h, which map the shell onto itself. So only the fully
// symmetric (A1g) modes take part: u(gX) = g u(X) for all g. A basis of that subspace has one
// vector per orbit and per direction fixed by the orbit representative's stabiliser (502
// vectors instead of 3N = 21960), and the reduced D is small enough for a dense eigensolver.
// Velocity Verlet from rest advances each mode exactly as cos(omega~ n dt) with
// sin(omega~ dt/2) = omega dt/2 (x_1 = x_0 (1 - omega^2 dt^2/2) = x_0 cos(omega~ dt)), so the
// predicted signal sum_m a_m cos(omega~_m t) is what the solver must reproduce, up to the
// geometric nonlinearity at strain eps (linear in eps, see below). The period is read off both
// signals by the same zero-crossing interpolation, so the interpolation error cancels too.
// The measured dominant mode (87 % of the signal) is omega = 0.31629 = 0.942 x B23: the lattice
// deficit of this shell, now an output of the oracle rather than a band.
//
// Everything in the oracle (the 18 spring offsets, k = 2E/5, M = rho_s, the stiffness, the
// Verlet phase) is written here from the paper, sharing no code with the solver: a 1 % error in
// k or M moves the simulated period by 0.5 % against it.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include "lbmlsm/solid/lattice_spring_solver.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "lbmlsm/solid/time_step_stability.hpp"
#include "solid_test_support.hpp"

namespace lbmlsm::solid {
namespace {

// The 48 signed permutation matrices of the cube group O_h.
std::vector<Eigen::Matrix3d> cube_group() {
  std::vector<Eigen::Matrix3d> group;
  std::array<int, 3> perm = {0, 1, 2};
  do {
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d g = Eigen::Matrix3d::Zero();
      for (int r = 0; r < 3; ++r) g(r, perm[r]) = ((signs >> r) & 1) ? -1.0 : 1.0;
      group.push_back(g);
    }
  } while (std::next_permutation(perm.begin(), perm.end()));
  return group;
}

struct ModalSignal {
  std::vector<double> omega;      // A1g normal-mode frequencies (continuous time)
  std::vector<double> amplitude;  // a_m: contribution of mode m to the observable at t = 0
  double initial = 0.0;           // observable at t = 0: eps <|X|>
  std::size_t dimension = 0;      // size of the A1g subspace
};

// A1g modes of the network on `sites` (centred on the lattice origin, O_h-invariant) for the
// initial state u0 = strain * X at rest, observed through (1/N) sum r^.u.
ModalSignal symmetric_modes(const std::vector<Eigen::Vector3i>& sites, double E, double rho,
                            double strain) {
  const double k = 2.0 * E / 5.0, M = rho;  // Sec. II B with dx = 1
  const std::vector<Eigen::Matrix3d> group = cube_group();
  const auto index = test::site_index(sites);
  const std::size_t n = sites.size();
  // Orbits, keyed by the representative (|x| >= |y| >= |z| >= 0), and the operation taking
  // each node's representative to it.
  std::map<std::array<int, 3>, int> orbit_of_rep;
  std::vector<Eigen::Vector3d> reps;
  std::vector<int> orbit(n), orbit_size;
  std::vector<Eigen::Matrix3d> to_node(n);
  for (std::size_t i = 0; i < n; ++i) {
    std::array<int, 3> a = {std::abs(sites[i].x()), std::abs(sites[i].y()),
                            std::abs(sites[i].z())};
    std::sort(a.begin(), a.end(), std::greater<int>());
    auto [it, inserted] = orbit_of_rep.try_emplace(a, static_cast<int>(reps.size()));
    if (inserted) {
      reps.emplace_back(a[0], a[1], a[2]);
      orbit_size.push_back(0);
    }
    orbit[i] = it->second;
    ++orbit_size[it->second];
    const Eigen::Vector3d x = sites[i].cast<double>();
    for (const Eigen::Matrix3d& g : group) {
      if ((g * reps[it->second] - x).norm() < 1e-12) {
        to_node[i] = g;
        break;
      }
    }
  }
  // Per orbit: orthonormal basis of the directions fixed by the stabiliser of the
  // representative (range of the projector averaging over the stabiliser).
  std::vector<Eigen::MatrixXd> fixed(reps.size());
  std::vector<int> offset(reps.size());
  int dim = 0;
  for (std::size_t o = 0; o < reps.size(); ++o) {
    Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
    int count = 0;
    for (const Eigen::Matrix3d& g : group) {
      if ((g * reps[o] - reps[o]).norm() < 1e-12) {
        P += g;
        ++count;
      }
    }
    P /= count;
    EXPECT_EQ(count * orbit_size[o], 48);  // orbit-stabiliser: the set is O_h-invariant
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (P + P.transpose()));
    std::vector<Eigen::Vector3d> cols;
    for (int c = 0; c < 3; ++c)
      if (es.eigenvalues()(c) > 0.5) cols.push_back(es.eigenvectors().col(c));
    fixed[o].resize(3, static_cast<Eigen::Index>(cols.size()));
    for (std::size_t c = 0; c < cols.size(); ++c) fixed[o].col(static_cast<Eigen::Index>(c)) = cols[c];
    offset[o] = dim;
    dim += static_cast<int>(cols.size());
  }
  // Basis vector (o, c) at node i of orbit o: g_i v_c / sqrt(|orbit|) (well defined, since v_c
  // is fixed by the stabiliser; unit norm; disjoint supports for different orbits).
  auto basis_at = [&](std::size_t i) {
    return Eigen::MatrixXd(to_node[i] * fixed[orbit[i]] / std::sqrt(double(orbit_size[orbit[i]])));
  };
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(dim, dim);
  Eigen::VectorXd c0 = Eigen::VectorXd::Zero(dim), w = Eigen::VectorXd::Zero(dim);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::MatrixXd bi = basis_at(i);
    const Eigen::Vector3d x = sites[i].cast<double>();
    c0.segment(offset[orbit[i]], bi.cols()) += bi.transpose() * (strain * x);
    w.segment(offset[orbit[i]], bi.cols()) += bi.transpose() * x.normalized() / double(n);
    for (const Eigen::Vector3i& e : test::spring_offsets()) {
      const Eigen::Vector3i s = sites[i] + e;
      const auto it = index.find({s.x(), s.y(), s.z()});
      if (it == index.end()) continue;
      const std::size_t j = static_cast<std::size_t>(it->second);
      const Eigen::Vector3d u = e.cast<double>().normalized();
      // Bond stretch n.(u_j - u_i) in reduced coordinates (nonzero on the <= 6 basis vectors
      // of the two orbits); each bond is seen twice: k/2 each.
      std::vector<std::pair<int, double>> d;
      const Eigen::VectorXd dj = basis_at(j).transpose() * u;
      const Eigen::VectorXd di = bi.transpose() * u;
      for (Eigen::Index c = 0; c < dj.size(); ++c) d.emplace_back(offset[orbit[j]] + c, dj(c));
      for (Eigen::Index c = 0; c < di.size(); ++c) d.emplace_back(offset[orbit[i]] + c, -di(c));
      for (const auto& [p, dp] : d)
        for (const auto& [q, dq] : d) K(p, q) += 0.5 * k * dp * dq;
    }
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> modes(K / M);
  ModalSignal out;
  out.dimension = static_cast<std::size_t>(dim);
  out.initial = w.dot(c0);
  for (Eigen::Index m = 0; m < dim; ++m) {
    const Eigen::VectorXd psi = modes.eigenvectors().col(m);
    out.omega.push_back(std::sqrt(std::max(modes.eigenvalues()(m), 0.0)));
    out.amplitude.push_back(w.dot(psi) * psi.dot(c0));
  }
  return out;
}

// Zero crossings of a sampled signal y(1..), linear interpolation (the same for both signals).
template <class F>
std::vector<double> zero_crossings(F&& signal_at, double y0, int steps) {
  std::vector<double> crossings;
  double previous = y0;
  for (int n = 1; n <= steps; ++n) {
    const double now = signal_at(n);
    if ((previous > 0.0) != (now > 0.0)) crossings.push_back(n - now / (now - previous));
    previous = now;
  }
  return crossings;
}

TEST(SolidBreathing, InVacuoPeriodMatchesDiscreteNormalModesAndCentreOfMassFixed) {
  const double R = 12.0, h = 4.0, E = 67.5, rho = 11.25, nu = 0.25;
  // Strain 1e-3 (the paper's runs use 1e-2): the geometric nonlinearity shifts the period by
  // -0.056 x strain relative (measured: -5.6e-4, -6.7e-5, -6.8e-6 at strain 1e-2, 1e-3, 1e-4,
  // i.e. linear in the strain, so the linear theory is confirmed to < 1e-5).
  const double strain = 1e-3;
  const Eigen::Vector3d center(30.5, 40.25, 50.0);
  const std::vector<Eigen::Vector3i> sites = spherical_shell_sites(R, h);
  SpringNetwork net(sites, center, E, rho);
  const StabilityReport stability = check_stability(net, 0, 1.0);
  LatticeSpringSolver solver(std::move(net), stability.substeps, 1.0);
  solver.apply_radial_strain(center, strain);

  const Eigen::Vector3d com0 = solver.observables(center).center_of_mass;
  const double sim0 = solver.observables(center).mean_radial_displacement;
  double max_com_shift = 0.0;
  const int steps = 80;  // 80 coupling steps x 4 substeps = 320 LSM steps ~ 4 periods
  std::vector<double> simulated;
  for (int n = 1; n <= steps; ++n) {
    solver.advance();
    const SolidObservables obs = solver.observables(center);
    max_com_shift = std::max(max_com_shift, (obs.center_of_mass - com0).norm());
    simulated.push_back(obs.mean_radial_displacement);
  }
  const std::vector<double> sim_cross =
      zero_crossings([&](int n) { return simulated[n - 1]; }, sim0, steps);

  // Oracle: A1g normal modes, advanced by velocity Verlet at the LSM step the solver uses
  // (the substep count itself is checked in test_stability.cpp).
  const ModalSignal modes = symmetric_modes(sites, E, rho, strain);
  const double dt = 1.0 / stability.substeps;
  std::vector<double> omega_verlet;
  for (double w : modes.omega) omega_verlet.push_back(2.0 / dt * std::asin(0.5 * w * dt));
  auto predicted = [&](double t) {
    double y = 0.0;
    for (std::size_t m = 0; m < modes.omega.size(); ++m)
      y += modes.amplitude[m] * std::cos(omega_verlet[m] * t);
    return y;
  };
  const std::vector<double> pred_cross =
      zero_crossings([&](int n) { return predicted(n); }, predicted(0.0), steps);
  std::size_t dominant = 0;
  for (std::size_t m = 0; m < modes.omega.size(); ++m)
    if (std::abs(modes.amplitude[m]) > std::abs(modes.amplitude[dominant])) dominant = m;

  ASSERT_GE(sim_cross.size(), 3u);
  ASSERT_GE(pred_cross.size(), 3u);
  const double period = sim_cross[2] - sim_cross[0];
  const double period_theory = pred_cross[2] - pred_cross[0];
  const double omega0 = std::sqrt(2.0 * E / (rho * (1.0 - nu))) / R;  // Lamb, Eq. (17)
  const double omega_b23 = 0.3357895;  // B23 at h/R = 1/3 (see the header)
  LBMLSM_REPORT(
      "breathing R=12 h=4 (%zu nodes, %d substeps, A1g subspace %zu): period %.5f, discrete "
      "normal-mode theory %.5f (rel. diff %.2e); dominant mode omega %.6f (%.1f %% of the "
      "signal) = %.4f x B23, %.4f x Lamb; max centre-of-mass shift %.2e",
      sites.size(), solver.substeps(), modes.dimension, period, period_theory,
      period / period_theory - 1.0, modes.omega[dominant],
      100.0 * modes.amplitude[dominant] / modes.initial, modes.omega[dominant] / omega_b23,
      modes.omega[dominant] / omega0, max_com_shift);
  // The A1g basis represents the initial state and the observable exactly: the projected
  // w.c0 (= sum of the modal amplitudes) is the simulated initial value eps <|X|>.
  EXPECT_NEAR(modes.initial, sim0, 1e-12 * sim0);
  // Simulated period = discrete linear theory. Measured -6.7e-5 (the nonlinearity above);
  // tolerance 2e-4 = 3x that. A 1 % error in k or M moves the period by 5e-3.
  EXPECT_NEAR(period / period_theory, 1.0, 2e-4);
  // The lattice shell is softer than the continuum (surface deficit, docs/validation.md).
  EXPECT_LT(modes.omega[dominant], omega_b23);
  EXPECT_LT(max_com_shift, 1e-10);
  EXPECT_LT((com0 - center).norm(), 1e-10);  // symmetric shell: centre of mass = C
}

}  // namespace
}  // namespace lbmlsm::solid
