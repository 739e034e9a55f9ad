// Test 6: the spherical shell of simple-cubic sites (paper Sec. III A, Appendix B).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <set>
#include <string>
#include <tuple>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "lbmlsm/solid/spring_network.hpp"
#include "solid_test_support.hpp"

namespace lbmlsm::solid {
namespace {

using Key = std::tuple<int, int, int>;

TEST(SolidShellLattice, NodeCountMatchesShellVolume) {
  const double R = 20.0, h = 6.0;
  const auto sites = spherical_shell_sites(R, h);
  // One node per unit cell: N ≈ (4π/3)(a³ − b³) = 4πR²h (1 + h²/(12R²)). (The brief's
  // "4πRh(...)" lacks a factor R.) The lattice-point count of a shell deviates from its volume
  // by a surface-discretisation term, here well below the 2 % tolerance.
  const double volume = 4.0 * std::numbers::pi * R * R * h * (1.0 + h * h / (12.0 * R * R));
  LBMLSM_REPORT("shell R=%g h=%g: %zu sites, volume %.1f, ratio %.5f", R, h, sites.size(), volume,
                sites.size() / volume);
  EXPECT_NEAR(static_cast<double>(sites.size()) / volume, 1.0, 0.02);

  // Paper shell R = 50, h = 10 for reference (count only).
  const auto paper = spherical_shell_sites(50.0, 10.0);
  const double paper_volume = 4.0 * std::numbers::pi * 2500.0 * 10.0 * (1.0 + 100.0 / 30000.0);
  LBMLSM_REPORT("shell R=50 h=10: %zu sites, volume %.1f, ratio %.5f", paper.size(), paper_volume,
                paper.size() / paper_volume);
  EXPECT_NEAR(static_cast<double>(paper.size()) / paper_volume, 1.0, 0.01);
}

TEST(SolidShellLattice, RadiiOrderAndCubicSymmetry) {
  const double R = 20.0, h = 6.0;
  const auto sites = spherical_shell_sites(R, h);
  std::set<Key> set;
  for (std::size_t n = 0; n < sites.size(); ++n) {
    const Eigen::Vector3i& s = sites[n];
    const double r = s.cast<double>().norm();
    EXPECT_GE(r, R - h / 2.0);
    EXPECT_LT(r, R + h / 2.0);
    if (n > 0) {  // strictly increasing lexicographic order: deterministic, no duplicates
      const Eigen::Vector3i& p = sites[n - 1];
      EXPECT_LT(std::make_tuple(p.x(), p.y(), p.z()), std::make_tuple(s.x(), s.y(), s.z()));
    }
    set.emplace(s.x(), s.y(), s.z());
  }
  for (const auto& [i, j, k] : set) {
    EXPECT_TRUE(set.count({-i, j, k}) && set.count({i, -j, k}) && set.count({i, j, -k}))
        << "reflection of (" << i << "," << j << "," << k << ")";
    EXPECT_TRUE(set.count({j, i, k}) && set.count({i, k, j}) && set.count({k, j, i}))
        << "permutation of (" << i << "," << j << "," << k << ")";
  }
  // Completeness: every site of the bounding cube inside the shell is present.
  int inside = 0;
  for (int i = -23; i <= 23; ++i)
    for (int j = -23; j <= 23; ++j)
      for (int k = -23; k <= 23; ++k) {
        const double r2 = i * i + j * j + k * k;
        inside += r2 >= 17.0 * 17.0 && r2 < 23.0 * 23.0;
      }
  EXPECT_EQ(static_cast<std::size_t>(inside), sites.size());
}

TEST(SolidShellLattice, RejectsBadGeometry) {
  auto message = [](double R, double h) -> std::string {
    try {
      spherical_shell_sites(R, h);
    } catch (const lbmlsm::Error& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(message(0.0, 1.0).find("R = 0"), std::string::npos);
  EXPECT_NE(message(-3.0, 1.0).find("R = -3"), std::string::npos);
  EXPECT_NE(message(10.0, 0.0).find("h = 0"), std::string::npos);
  EXPECT_NE(message(10.0, -1.0).find("h = -1"), std::string::npos);
  EXPECT_NE(message(10.0, 20.0).find("h = 20"), std::string::npos);  // h = 2R: b = 0
  EXPECT_NE(message(10.0, 25.0).find("2R = 20"), std::string::npos);
  EXPECT_FALSE(message(std::numeric_limits<double>::quiet_NaN(), 1.0).empty());
  EXPECT_FALSE(message(10.0, std::numeric_limits<double>::infinity()).empty());
  EXPECT_NO_THROW(spherical_shell_sites(10.0, 19.9));
}

TEST(SolidShellLattice, NetworkRejectsDuplicateSitesAndBadMaterial) {
  std::vector<Eigen::Vector3i> sites = test::box_sites(2, 2, 2);
  EXPECT_THROW(SpringNetwork(sites, Eigen::Vector3d::Zero(), 0.0, 1.0), lbmlsm::Error);
  EXPECT_THROW(SpringNetwork(sites, Eigen::Vector3d::Zero(), 1.0, -1.0), lbmlsm::Error);
  EXPECT_THROW(SpringNetwork({}, Eigen::Vector3d::Zero(), 1.0, 1.0), lbmlsm::Error);
  sites.push_back(sites[3]);
  EXPECT_THROW(SpringNetwork(sites, Eigen::Vector3d::Zero(), 1.0, 1.0), lbmlsm::Error);
  // A 2³ cube: 12 {100} bonds and 12 {110} face diagonals.
  const SpringNetwork cube(test::box_sites(2, 2, 2), Eigen::Vector3d::Zero(), 1.0, 1.0);
  EXPECT_EQ(cube.bond_count(), 24u);
  EXPECT_EQ(cube.coordination(0), 6);  // 3 edges + 3 face diagonals
  // Sparse site set (far-apart sites) exercises the sorted-key lookup instead of the grid.
  const SpringNetwork sparse({{0, 0, 0}, {1, 0, 0}, {4000, 0, 0}, {4000, 1, 1}, {0, 0, 4000}},
                             Eigen::Vector3d::Zero(), 1.0, 1.0);
  EXPECT_EQ(sparse.bond_count(), 2u);
}

}  // namespace
}  // namespace lbmlsm::solid
