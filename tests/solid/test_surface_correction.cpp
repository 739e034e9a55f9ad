// The membrane surface correction (shell.surface_correction = MEMBRANE, surface_correction.hpp):
// the membrane stiffness T of bulk and surface nodes against hand-counted values, the energy
// identity Σ_bonds k_ij e_ij = Σ_i s_i W_i that the derivation rests on, and the scaled
// kernels (forces = −∇E, sweep = reference, dynamical matrix = −∂F/∂x / M, thread independence).
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "lbmlsm/solid/spring_network.hpp"
#include "lbmlsm/solid/surface_correction.hpp"
#include "solid_test_support.hpp"

namespace lbmlsm::solid {
namespace {

constexpr double kE = 67.5, kRho = 11.25;

std::size_t node_at(const SpringNetwork& net, const Eigen::Vector3i& site) {
  const auto& s = net.sites();
  return static_cast<std::size_t>(std::find(s.begin(), s.end(), site) - s.begin());
}

// A node with all 18 springs: T = 4·1 ({100} in the plane) + 4·2 ({110} in the plane)
// + 8·2·(1/2)² ({110} at 45°) = 16 for the normal z; the network is isotropic (C11 − C12 =
// 2C44), so the same for every normal. Round-off of a sum of 18 terms: ~1e-15.
TEST(SurfaceCorrection, BulkNodeHasBulkMembraneStiffnessForEveryNormal) {
  const SpringNetwork net(test::box_sites(3, 3, 3), Eigen::Vector3d::Zero(), kE, kRho);
  const std::size_t centre = node_at(net, Eigen::Vector3i(1, 1, 1));
  ASSERT_EQ(net.coordination(centre), 18);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g;
  std::vector<Eigen::Vector3d> normals = {{0, 0, 1}, {1, 1, 0}, {1, 1, 1}, {1, 2, 3}};
  for (int r = 0; r < 4; ++r) normals.emplace_back(g(rng), g(rng), g(rng));
  for (const auto& n : normals) {
    EXPECT_NEAR(membrane_stiffness(net, centre, n.normalized()), kBulkMembraneStiffness, 1e-13)
        << "normal " << n.transpose();
  }
}

// The top face of a (100) slab, normal z: the missing springs are (0,0,1) (along the normal,
// T contribution 0) and the four (±1,0,1), (0,±1,1) (2·(1/2)² each), so T = 16 − 2 = 14 and
// s = 8/7; a middle-layer node of the same slab has everything (s = 1).
TEST(SurfaceCorrection, FlatFaceNodeCountedByHand) {
  const SpringNetwork net(test::box_sites(5, 5, 3), Eigen::Vector3d::Zero(), kE, kRho);
  const std::size_t top = node_at(net, Eigen::Vector3i(2, 2, 2));
  const std::size_t middle = node_at(net, Eigen::Vector3i(2, 2, 1));
  const Eigen::Vector3d z(0, 0, 1);
  EXPECT_NEAR(membrane_stiffness(net, top, z), 14.0, 1e-14);
  EXPECT_NEAR(membrane_stiffness(net, middle, z), 16.0, 1e-14);
}

// The shell's scales: 1 for the nodes with all 18 springs, ≥ 1 elsewhere (T_i ≤ T_bulk), and
// bounded: the worst staircase node keeps 3/8 of the bulk membrane stiffness (measured max
// s = 2.67 at R = 12 and 20); s < 4 is required, a larger one would raise ω_max markedly.
TEST(SurfaceCorrection, ShellScalesAreOneInTheBulkAndBoundedAtTheSurface) {
  for (const auto& [R, h] : {std::pair{12.0, 2.0}, std::pair{12.0, 4.0}, std::pair{20.0, 4.0}}) {
    const SpringNetwork net(spherical_shell_sites(R, h), Eigen::Vector3d(0.5, 0, -2), kE, kRho);
    const auto s = membrane_stiffness_scales(net, Eigen::Vector3d(0.5, 0, -2));
    double hi = 0.0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (net.coordination(i) == 18) {
        EXPECT_NEAR(s[i], 1.0, 1e-14) << "node " << i;
      }
      EXPECT_GE(s[i], 1.0 - 1e-14) << "node " << i;
      hi = std::max(hi, s[i]);
    }
    LBMLSM_REPORT("R = %g, h = %g: largest scale %.4f", R, h, hi);
    EXPECT_LT(hi, 4.0);
  }
}

// The derivation's identity: with k_ij = k(s_i + s_j)/2 the energy of a homogeneous strain is
// Σ_i s_i W_i, W_i = (k/4) Σ_{springs of i} l²(n·ε·n)²; with s_i = T_bulk/T_i (normal z) and the
// membrane strain ε = e(I − zzᵀ) every node of a 6×5×3 box, edges and corners included, then
// holds the bulk W = (k/4)·16 e², so E = 4 k e² N. The uncorrected box is softer (its missing
// springs). Tolerance: the springs' nonlinearity, relative O(e) = 1e-6, asserted 1e-5.
TEST(SurfaceCorrection, CorrectedBoxHoldsTheBulkMembraneEnergyPerNode) {
  SpringNetwork net(test::box_sites(6, 5, 3), Eigen::Vector3d(0.25, 1.5, -3), kE, kRho);
  const Eigen::Vector3d z(0, 0, 1);
  std::vector<double> s(net.node_count());
  for (std::size_t i = 0; i < s.size(); ++i)
    s[i] = kBulkMembraneStiffness / membrane_stiffness(net, i, z);
  const double e = 1e-6;
  NodeArrays x = net.reference_positions();
  for (std::size_t i = 0; i < x.size(); ++i) {
    x.x[i] *= 1.0 + e;
    x.y[i] *= 1.0 + e;
  }
  const double bulk = 4.0 * net.spring_constant() * e * e * static_cast<double>(net.node_count());
  const double uncorrected = net.elastic_energy(x);
  net.set_stiffness_scales(s);
  const double corrected = net.elastic_energy(x);
  LBMLSM_REPORT("box membrane energy / bulk: uncorrected %.6f, corrected %.9f", uncorrected / bulk,
                corrected / bulk);
  EXPECT_NEAR(corrected / bulk, 1.0, 1e-5);
  EXPECT_LT(uncorrected / bulk, 0.9);
}

bool bitwise_equal(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0;
}

// Scales of exactly 1 are the paper's network: k/2 + k/2 = k exactly, so the same bits.
TEST(SurfaceCorrection, UnitScalesGiveThePapersForcesBitForBit) {
  const auto sites = spherical_shell_sites(9.0, 3.0);
  const SpringNetwork plain(sites, Eigen::Vector3d::Zero(), kE, kRho);
  SpringNetwork ones(sites, Eigen::Vector3d::Zero(), kE, kRho);
  ones.set_stiffness_scales(std::vector<double>(sites.size(), 1.0));
  const NodeArrays x = test::perturbed(plain.reference_positions(), 0.05, 3);
  NodeArrays f0, f1;
  plain.compute_spring_forces(x, f0);
  ones.compute_spring_forces(x, f1);
  EXPECT_TRUE(bitwise_equal(f0.x, f1.x) && bitwise_equal(f0.y, f1.y) && bitwise_equal(f0.z, f1.z));
  EXPECT_EQ(plain.elastic_energy(x), ones.elastic_energy(x));
}

// The scaled kernels on a corrected shell, perturbed into the nonlinear regime: forces = −∇E by
// central differences (step 1e-5: truncation and round-off ~1e-9 of the rms force, asserted
// 1e-7 as in test_forces), plane sweep = reference kernel (summation order only: 1e-13 of the
// rms force), Σ F = 0 (round-off), 1 and 2 threads bit for bit, and the dynamical matrix
// equal to −(F(X + δu) − F(X − δu))/(2δM) at the rest state (linear forces: only round-off and
// the O(δ²) geometric term, δ = 1e-6: asserted 1e-8 relative).
TEST(SurfaceCorrection, ScaledKernelsAreConsistent) {
  SpringNetwork net(spherical_shell_sites(6.0, 3.0), Eigen::Vector3d(1, 2, 3), kE, kRho);
  ASSERT_TRUE(net.plane_sweep());
  net.set_stiffness_scales(membrane_stiffness_scales(net, Eigen::Vector3d(1, 2, 3)));
  NodeArrays x = test::perturbed(net.reference_positions(), 0.1, 11);
  NodeArrays f, f_ref;
  net.compute_spring_forces(x, f);
  net.reference_spring_forces(x, f_ref);
  double f_rms = 0.0, sweep_diff = 0.0;
  Eigen::Vector3d total = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < f.size(); ++i) {
    f_rms += f.x[i] * f.x[i] + f.y[i] * f.y[i] + f.z[i] * f.z[i];
    sweep_diff = std::max({sweep_diff, std::abs(f.x[i] - f_ref.x[i]), std::abs(f.y[i] - f_ref.y[i]),
                           std::abs(f.z[i] - f_ref.z[i])});
    total += Eigen::Vector3d(f.x[i], f.y[i], f.z[i]);
  }
  f_rms = std::sqrt(f_rms / (3.0 * f.size()));
  EXPECT_LT(sweep_diff, 1e-13 * f_rms);
  EXPECT_LT(total.norm(), 1e-12 * f_rms * static_cast<double>(f.size()));

  const double h = 1e-5;
  double worst = 0.0;
  for (std::size_t i = 0; i < x.size(); i += 7) {
    for (int c = 0; c < 3; ++c) {
      std::vector<double>& comp = c == 0 ? x.x : c == 1 ? x.y : x.z;
      const double analytic = c == 0 ? f.x[i] : c == 1 ? f.y[i] : f.z[i];
      const double saved = comp[i];
      comp[i] = saved + h;
      const double e_plus = net.elastic_energy(x);
      comp[i] = saved - h;
      const double e_minus = net.elastic_energy(x);
      comp[i] = saved;
      worst = std::max(worst, std::abs(-(e_plus - e_minus) / (2 * h) - analytic) /
                                  std::max(std::abs(analytic), f_rms));
    }
  }
  EXPECT_LT(worst, 1e-7);

  NodeArrays f1, f2;
  omp_set_num_threads(1);
  net.compute_spring_forces(x, f1);
  omp_set_num_threads(2);
  net.compute_spring_forces(x, f2);
  EXPECT_TRUE(bitwise_equal(f1.x, f2.x) && bitwise_equal(f1.y, f2.y) && bitwise_equal(f1.z, f2.z));

  const NodeArrays u = test::perturbed(NodeArrays(net.reference_positions()), 1.0, 5);
  NodeArrays du = u;
  const NodeArrays& X = net.reference_positions();
  for (std::size_t i = 0; i < u.size(); ++i) {
    du.x[i] -= X.x[i];
    du.y[i] -= X.y[i];
    du.z[i] -= X.z[i];
  }
  const double delta = 1e-6;
  NodeArrays plus = X, minus = X, fp, fm, d;
  for (std::size_t i = 0; i < X.size(); ++i) {
    plus.x[i] += delta * du.x[i];
    plus.y[i] += delta * du.y[i];
    plus.z[i] += delta * du.z[i];
    minus.x[i] -= delta * du.x[i];
    minus.y[i] -= delta * du.y[i];
    minus.z[i] -= delta * du.z[i];
  }
  net.compute_spring_forces(plus, fp);
  net.compute_spring_forces(minus, fm);
  net.apply_dynamical_matrix(du, d);
  double num = 0.0, den = 0.0;
  for (std::size_t i = 0; i < X.size(); ++i) {
    const double m2 = 2.0 * delta * net.node_mass();
    const Eigen::Vector3d fd(-(fp.x[i] - fm.x[i]) / m2, -(fp.y[i] - fm.y[i]) / m2,
                             -(fp.z[i] - fm.z[i]) / m2);
    num = std::max(num, (fd - Eigen::Vector3d(d.x[i], d.y[i], d.z[i])).norm());
    den = std::max(den, fd.norm());
  }
  LBMLSM_REPORT("scaled kernels: sweep-reference %.1e, grad %.1e, D vs dF %.1e (relative)",
                sweep_diff / f_rms, worst, num / den);
  EXPECT_LT(num / den, 1e-8);
  // Gershgorin bounds the scaled spectrum (Lanczos Ritz value below it).
  EXPECT_LE(net.estimate_max_eigenvalue(), net.gershgorin_max_eigenvalue());
}

TEST(SurfaceCorrection, RefusesBadScales) {
  SpringNetwork net(test::box_sites(2, 2, 2), Eigen::Vector3d::Zero(), kE, kRho);
  EXPECT_THROW(net.set_stiffness_scales(std::vector<double>(7, 1.0)), Error);
  std::vector<double> s(8, 1.0);
  s[3] = 0.0;
  EXPECT_THROW(net.set_stiffness_scales(s), Error);
  s[3] = std::nan("");
  EXPECT_THROW(net.set_stiffness_scales(s), Error);
}

}  // namespace
}  // namespace lbmlsm::solid
