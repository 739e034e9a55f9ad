// The equivalent strain u_eq = √(2/3 u_ij u_ij) of paper Sec. III B (Figs. 7, 10), from the
// least-squares deformation gradient over each node's bonds (equivalent_strain.hpp).
//
// Oracle: under a uniform affine deformation x = A X + b every bond maps exactly, d_j = A D_j, so
// the fit must return F = A on every node, interior or surface, whatever bonds it has, and
// u_eq = √(2/3) ‖½(AᵀA − I)‖_F, written below in closed form for each deformation.
//
// Tolerance: x = A X + b is rounded to ~|x| ε_mach (|x| ≤ 11 here, ε_mach = 1.1e-16), so each
// bond vector d_j = x_j − x_i carries an absolute error ~2|x| ε_mach ≈ 3e-15; F = B G⁻¹ averages
// them with weights of order |D_j| / λ_min(G), and u_eq is linear in that error. Measured: max
// |Δu_eq| 2.1e-15, max |ΔF| 2.8e-15 (box and shell below); the bound used is 1e-13, ~35× the
// measured value and far below every non-zero analytic value tested (≥ 8e-3).
#include <gtest/gtest.h>
#include <omp.h>

#include <Eigen/Geometry>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "lbmlsm/solid/equivalent_strain.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "lbmlsm/solid/spring_network.hpp"
#include "solid_test_support.hpp"

namespace lbmlsm::solid {
namespace {

constexpr double kTolerance = 1e-13;  // see the file comment (measured ≤ 2.8e-15)
/// λ_min(G) above which a node's bonds span 3-D space (see EveryNodeOfAShell...).
constexpr double kSpans = 1e-6;

NodeArrays affine(const NodeArrays& X, const Eigen::Matrix3d& A, const Eigen::Vector3d& b) {
  NodeArrays x = X;
  for (std::size_t i = 0; i < X.size(); ++i) {
    const Eigen::Vector3d p = A * Eigen::Vector3d(X.x[i], X.y[i], X.z[i]) + b;
    x.x[i] = p.x(), x.y[i] = p.y(), x.z[i] = p.z();
  }
  return x;
}

struct Case {
  const char* name;
  Eigen::Matrix3d A;
  double u_eq;  // analytic, closed form
};

std::vector<Case> cases() {
  std::vector<Case> out;
  const double e = 0.01;  // uniaxial stretch along x: u_xx = e + e²/2, u_eq = √(2/3) |u_xx|
  out.push_back({"stretch", Eigen::Vector3d(1 + e, 1, 1).asDiagonal().toDenseMatrix(),
                 std::sqrt(2.0 / 3.0) * (e + e * e / 2)});
  // Pure shear (volume-preserving): F = diag(λ, 1/λ, 1), u = diag((λ² − 1)/2, (λ⁻² − 1)/2, 0).
  const double l = 1.02;
  const double uxx = (l * l - 1) / 2, uyy = (1 / (l * l) - 1) / 2;
  out.push_back({"pure shear", Eigen::Vector3d(l, 1 / l, 1).asDiagonal().toDenseMatrix(),
                 std::sqrt(2.0 / 3.0 * (uxx * uxx + uyy * uyy))});
  // Simple shear x += γ y: u = ½[[0, γ, 0], [γ, γ², 0], [0, 0, 0]], u_ij u_ij = γ²/2 + γ⁴/4.
  const double g = 0.015;
  Eigen::Matrix3d simple = Eigen::Matrix3d::Identity();
  simple(0, 1) = g;
  out.push_back({"simple shear", simple, std::sqrt(2.0 / 3.0 * (g * g / 2 + g * g * g * g / 4))});
  // Rigid rotation by 0.7 rad about a skew axis: Green–Lagrange strain exactly 0.
  const Eigen::Matrix3d Q =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, -3).normalized()).toRotationMatrix();
  out.push_back({"rotation", Q, 0.0});
  // Rotation after a dilatation (1 + ε) I: u = (ε + ε²/2) I, u_eq = √2 |ε + ε²/2| (the
  // rotation must not change it).
  const double d = -0.008;
  out.push_back({"rotated dilatation", Q * (1 + d), std::sqrt(2.0) * std::abs(d + d * d / 2)});
  // Rotation after a stretch combined with a pure shear, S = diag((1 + e)λ, 1/λ, 1): the
  // strain is S's, u = diag((((1 + e)λ)² − 1)/2, (λ⁻² − 1)/2, 0).
  const Eigen::Matrix3d S = Eigen::Vector3d((1 + e) * l, 1 / l, 1).asDiagonal();
  const double a = (std::pow((1 + e) * l, 2) - 1) / 2, c = (1 / (l * l) - 1) / 2;
  out.push_back({"rotated stretch + shear", Q * S, std::sqrt(2.0 / 3.0 * (a * a + c * c))});
  return out;
}

void expect_affine_exact(const SpringNetwork& network, const char* what) {
  const EquivalentStrain strain(network);
  const NodeArrays& X = network.reference_positions();
  const Eigen::Vector3d shift(0.37, -1.25, 2.5);
  for (const Case& c : cases()) {
    const NodeArrays x = affine(X, c.A, shift);
    std::vector<double> u_eq;
    strain.compute(x, u_eq);
    ASSERT_EQ(u_eq.size(), network.node_count());
    double max_u = 0.0, max_F = 0.0;
    int worst_coordination = SpringNetwork::kSlots;
    for (std::size_t i = 0; i < network.node_count(); ++i) {
      if (!strain.fitted(i)) continue;
      max_u = std::max(max_u, std::abs(u_eq[i] - c.u_eq));
      max_F = std::max(max_F, (strain.deformation_gradient(x, i) - c.A).cwiseAbs().maxCoeff());
      worst_coordination = std::min(worst_coordination, network.coordination(i));
      ASSERT_NEAR(u_eq[i], c.u_eq, kTolerance)
          << what << ", " << c.name << ": node " << i << " with " << network.coordination(i)
          << " bonds";
    }
    EXPECT_LE(max_F, kTolerance) << what << ", " << c.name;
    LBMLSM_REPORT("%s, %s: u_eq = %.6g, max |u_eq - analytic| = %.2g, max |F - A| = %.2g "
                  "(fewest bonds on a node: %d)",
                  what, c.name, c.u_eq, max_u, max_F, worst_coordination);
  }
}

TEST(SolidEquivalentStrain, AffineDeformationIsExactOnEveryNodeOfABox) {
  // A 6 × 5 × 4 block: faces, edges and corners (a corner node has 6 bonds: 3 {100}, 3 {110}).
  const SpringNetwork box(test::box_sites(6, 5, 4), Eigen::Vector3d(-2.5, -2.0, -1.5), 1.0, 1.0);
  const EquivalentStrain strain(box);
  EXPECT_EQ(strain.degenerate_node_count(), 0u);
  expect_affine_exact(box, "box 6x5x4");
}

TEST(SolidEquivalentStrain, AffineDeformationIsExactOnEveryNodeOfAShell) {
  const SpringNetwork shell(spherical_shell_sites(8.0, 3.0), Eigen::Vector3d(0.5, 0.0, -0.25), 1.0,
                            1.0);
  const EquivalentStrain strain(shell);
  EXPECT_EQ(strain.degenerate_node_count(), 0u);
  std::size_t surface = 0;
  for (std::size_t i = 0; i < shell.node_count(); ++i)
    surface += shell.coordination(i) < SpringNetwork::kSlots;
  EXPECT_GT(surface, shell.node_count() / 2);  // R = 8, h = 3: most nodes are surface nodes
  expect_affine_exact(shell, "shell R=8 h=3");
}

// Every node of the shells that run (CI: h = 3, 4; paper: R = 50, h = 10) has bonds spanning 3-D
// space. Oracle: the smallest eigenvalue of G = Σ D Dᵀ, assembled from the test's own bond
// offsets and site lookup (no solver code). A singular G has λ_min = 0 to round-off (~1e-15);
// a spanning one has λ_min ≥ 3 in these shells (and ≥ 0.29 in the thin shell below, whose
// integer G can be badly conditioned), so kSpans = 1e-6 separates them cleanly.
TEST(SolidEquivalentStrain, EveryNodeOfAShellOfThicknessTwoOrMoreIsFitted) {
  for (const auto& [R, h] : std::vector<std::pair<double, double>>{
           {8, 2}, {8, 3}, {10, 4}, {12, 4}, {12.5, 2.5}, {16, 4}}) {
    const auto sites = spherical_shell_sites(R, h);
    const auto index = test::site_index(sites);
    double lambda_min = 1e9;
    for (const auto& s : sites) {
      Eigen::Matrix3d G = Eigen::Matrix3d::Zero();
      for (const Eigen::Vector3i& o : test::spring_offsets()) {
        const Eigen::Vector3i t = s + o;
        if (index.count({t.x(), t.y(), t.z()})) G += o.cast<double>() * o.cast<double>().transpose();
      }
      lambda_min = std::min(lambda_min, Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(G).eigenvalues()[0]);
    }
    const SpringNetwork shell(sites, Eigen::Vector3d::Zero(), 1.0, 1.0);
    const EquivalentStrain strain(shell);
    EXPECT_GT(lambda_min, kSpans) << "R = " << R << ", h = " << h;
    EXPECT_EQ(strain.degenerate_node_count(), 0u) << "R = " << R << ", h = " << h;
    LBMLSM_REPORT("shell R=%g h=%g: %zu nodes, smallest eigenvalue of G = %.3g, %zu unfitted", R, h,
                  sites.size(), lambda_min, strain.degenerate_node_count());
  }
  const SpringNetwork paper(spherical_shell_sites(50.0, 10.0), Eigen::Vector3d::Zero(), 25.0 / 16,
                            11.25);
  const auto start = std::chrono::steady_clock::now();
  const EquivalentStrain strain(paper);
  const auto built = std::chrono::steady_clock::now();
  std::vector<double> u_eq;
  strain.compute(paper.reference_positions(), u_eq);
  const auto done = std::chrono::steady_clock::now();
  EXPECT_EQ(strain.degenerate_node_count(), 0u) << "paper shell R = 50, h = 10";
  // Reference state: B = G exactly, F = G G⁻¹ = I up to the rounding of G⁻¹ (measured 2.6e-16).
  EXPECT_LE(*std::max_element(u_eq.begin(), u_eq.end()), kTolerance);
  LBMLSM_REPORT("paper shell R=50 h=10: %zu nodes, G^-1 in %.1f ms, u_eq of all nodes in %.1f ms "
                "(%d threads)",
                paper.node_count(), std::chrono::duration<double, std::milli>(built - start).count(),
                std::chrono::duration<double, std::milli>(done - built).count(),
                omp_get_max_threads());
}

// A monolayer-thin shell (h = 1) has nodes whose bonds all lie in one plane: no fit, u_eq NaN
// there and only there; the fitted nodes stay exact.
TEST(SolidEquivalentStrain, CoplanarBondsGiveNaNOnlyThere) {
  const auto sites = spherical_shell_sites(8.0, 1.0);
  const auto index = test::site_index(sites);
  const SpringNetwork shell(sites, Eigen::Vector3d::Zero(), 1.0, 1.0);
  const EquivalentStrain strain(shell);
  const Eigen::Matrix3d A = Eigen::Vector3d(1.01, 1, 1).asDiagonal();
  std::vector<double> u_eq;
  strain.compute(affine(shell.reference_positions(), A, Eigen::Vector3d::Zero()), u_eq);
  std::size_t singular = 0;
  for (std::size_t i = 0; i < sites.size(); ++i) {
    Eigen::Matrix3d G = Eigen::Matrix3d::Zero();
    for (const Eigen::Vector3i& o : test::spring_offsets()) {
      const Eigen::Vector3i t = sites[i] + o;
      if (index.count({t.x(), t.y(), t.z()})) G += o.cast<double>() * o.cast<double>().transpose();
    }
    const bool spans = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(G).eigenvalues()[0] > kSpans;
    singular += !spans;
    EXPECT_EQ(strain.fitted(i), spans) << "node " << i;
    if (spans) {
      EXPECT_NEAR(u_eq[i], std::sqrt(2.0 / 3.0) * (0.01 + 0.00005), kTolerance) << "node " << i;
    } else {
      EXPECT_TRUE(std::isnan(u_eq[i])) << "node " << i;
    }
  }
  EXPECT_GT(singular, 0u);
  EXPECT_EQ(strain.degenerate_node_count(), singular);
  LBMLSM_REPORT("shell R=8 h=1: %zu of %zu nodes have coplanar bonds (u_eq = NaN)", singular,
                sites.size());
}

// Per-node work only: the same bits for 1 and 2 threads (12 844 nodes ≥ kMinParallelNodes, so
// the OpenMP loop is really split).
TEST(SolidEquivalentStrain, SameBitsForAnyThreadCount) {
  const SpringNetwork shell(spherical_shell_sites(16.0, 4.0), Eigen::Vector3d::Zero(), 1.0, 1.0);
  ASSERT_GE(shell.node_count(), SpringNetwork::kMinParallelNodes);
  const EquivalentStrain strain(shell);
  const NodeArrays x = test::perturbed(shell.reference_positions(), 0.05, 7);
  const int threads = omp_get_max_threads();
  std::vector<double> one, two;
  omp_set_num_threads(1);
  strain.compute(x, one);
  omp_set_num_threads(2);
  strain.compute(x, two);
  omp_set_num_threads(threads);
  ASSERT_EQ(one.size(), two.size());
  for (std::size_t i = 0; i < one.size(); ++i) ASSERT_EQ(one[i], two[i]) << "node " << i;
  // Random node displacements of ±0.05 give strains of that order, not 0 and not NaN.
  const double max = *std::max_element(one.begin(), one.end());
  EXPECT_GT(max, 0.01);
  EXPECT_LT(max, 0.5);
}

}  // namespace
}  // namespace lbmlsm::solid
