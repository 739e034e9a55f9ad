// Test 1: elastic constants of the {100}+{110} lattice spring network (paper Sec. II B).
// Theory (central forces, one k for both bond families): C11 = 3k, C12 = C44 = k, hence
// E = (C11 − C12)(C11 + 2C12)/(C11 + C12) = 5k/2 and ν = C12/(C11 + C12) = 1/4, and the
// Zener ratio 2C44/(C11 − C12) = 1 (isotropic).
//
// Method: impose a uniform (affine) strain x = X + ε·X on a 12³ cube and read the virial stress
// (SpringNetwork::node_stress) of the nodes that have all 18 bonds: under an affine strain every
// such node sees exactly the bulk bond stretches, so its virial is the continuum stress.
// Strain size 1e-5: the model is geometrically nonlinear (|r| − r0), so σ/ε has relative
// corrections O(ε) = 1e-5, while the round-off in |r| − r0 is ~1e-16·|X|/ε ≈ 1e-10 for
// |X| ~ 10. Both are far below the 1e-4 relative tolerance used here (the spec asks for 1 %).
#include <gtest/gtest.h>

#include <Eigen/Core>

#include "lbmlsm/solid/spring_network.hpp"
#include "solid_test_support.hpp"

namespace lbmlsm::solid {
namespace {

constexpr double kE = 67.5;     // paper's Young's modulus (lattice units)
constexpr double kRho = 11.25;  // paper's density
constexpr double kStrain = 1e-5;
constexpr double kRelTol = 1e-4;

// Mean node_stress over full-coordination nodes for positions X + eps·X.
Eigen::Matrix3d bulk_stress(const SpringNetwork& net, const Eigen::Matrix3d& eps) {
  const NodeArrays& X = net.reference_positions();
  NodeArrays x = X;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const Eigen::Vector3d r(X.x[i], X.y[i], X.z[i]);
    const Eigen::Vector3d d = eps * r;
    x.x[i] += d.x();
    x.y[i] += d.y();
    x.z[i] += d.z();
  }
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  int count = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (net.coordination(i) != SpringNetwork::kSlots) continue;
    sum += net.node_stress(x, i);
    ++count;
  }
  EXPECT_EQ(count, 10 * 10 * 10);  // the interior of a 12³ cube
  return sum / count;
}

TEST(SolidElasticConstants, StiffnessTensorFromAffineStrain) {
  const SpringNetwork net(test::box_sites(12, 12, 12), Eigen::Vector3d(-5.5, -5.5, -5.5), kE, kRho);
  const double k = net.spring_constant();
  ASSERT_DOUBLE_EQ(k, 0.4 * kE);

  Eigen::Matrix3d uniaxial = Eigen::Matrix3d::Zero();
  uniaxial(0, 0) = kStrain;
  const Eigen::Matrix3d s1 = bulk_stress(net, uniaxial);
  const double c11 = s1(0, 0) / kStrain;
  const double c12 = s1(1, 1) / kStrain;
  EXPECT_NEAR(s1(2, 2), s1(1, 1), 1e-9 * std::abs(s1(1, 1)));  // cubic symmetry

  Eigen::Matrix3d shear = Eigen::Matrix3d::Zero();
  shear(0, 1) = shear(1, 0) = kStrain;  // engineering shear γ = 2ε_xy
  const Eigen::Matrix3d s2 = bulk_stress(net, shear);
  const double c44 = s2(0, 1) / (2.0 * kStrain);

  const double young = (c11 - c12) * (c11 + 2.0 * c12) / (c11 + c12);
  const double poisson = c12 / (c11 + c12);
  LBMLSM_REPORT("C11/k = %.8f C12/k = %.8f C44/k = %.8f  E = %.6f (5k/2 = %.6f) nu = %.8f", c11 / k,
                c12 / k, c44 / k, young, 2.5 * k, poisson);
  EXPECT_NEAR(c11 / (3.0 * k), 1.0, kRelTol);
  EXPECT_NEAR(c12 / k, 1.0, kRelTol);
  EXPECT_NEAR(c44 / k, 1.0, kRelTol);
  EXPECT_NEAR(young / kE, 1.0, kRelTol);  // E = 5k/2 = the modulus the network was built for
  EXPECT_NEAR(poisson / 0.25, 1.0, kRelTol);
  EXPECT_NEAR(2.0 * c44 / (c11 - c12), 1.0, kRelTol);  // isotropy (Zener ratio)
}

// Uniaxial stress: with ε_yy = ε_zz = −ν ε_xx and ν = 1/4 the lateral stresses vanish and
// σ_xx = E ε_xx.
TEST(SolidElasticConstants, UniaxialStressGivesYoungModulus) {
  const SpringNetwork net(test::box_sites(12, 12, 12), Eigen::Vector3d(-5.5, -5.5, -5.5), kE, kRho);
  Eigen::Matrix3d eps = Eigen::Matrix3d::Zero();
  eps(0, 0) = kStrain;
  eps(1, 1) = eps(2, 2) = -0.25 * kStrain;
  const Eigen::Matrix3d s = bulk_stress(net, eps);
  LBMLSM_REPORT("uniaxial stress: sigma_xx/eps = %.6f (E = %.6f), sigma_yy/sigma_xx = %.3e",
                s(0, 0) / kStrain, kE, s(1, 1) / s(0, 0));
  EXPECT_NEAR(s(0, 0) / kStrain / kE, 1.0, kRelTol);
  EXPECT_LT(std::abs(s(1, 1) / s(0, 0)), kRelTol);
  EXPECT_LT(std::abs(s(2, 2) / s(0, 0)), kRelTol);
}

// elastic_energy() of the whole cube under uniaxial strain ε: every {100}x bond stores
// (k/2)ε², every {110} bond with an x component (k/2)ε²/2, others nothing; an L³ cube has
// (L−1)L² bonds of each {100} kind and (L−1)²L of each {110} kind (4 kinds with an x component,
// each stretched by √2·ε/2), so E = (k/2)ε²[(L−1)L² + 2(L−1)²L] + O(ε³), i.e. the bulk energy
// density (k/2)ε²(1 + 2) = ½C11ε² with C11 = 3k.
TEST(SolidElasticConstants, ElasticEnergyOfUniaxialStrainMatchesBondCount) {
  const int L = 12;
  const SpringNetwork net(test::box_sites(L, L, L), Eigen::Vector3d::Zero(), kE, kRho);
  const double k = net.spring_constant();
  EXPECT_EQ(net.bond_count(),
            static_cast<std::size_t>(3 * (L - 1) * L * L + 6 * (L - 1) * (L - 1) * L));
  NodeArrays x = net.reference_positions();
  for (double& v : x.x) v *= 1.0 + kStrain;
  const double energy = net.elastic_energy(x);
  const double expected =
      0.5 * k * kStrain * kStrain * ((L - 1.0) * L * L + 2.0 * (L - 1.0) * (L - 1.0) * L);
  LBMLSM_REPORT("uniaxial-strain energy / bond-count prediction = %.8f", energy / expected);
  EXPECT_NEAR(energy / expected, 1.0, kRelTol);
}

}  // namespace
}  // namespace lbmlsm::solid
