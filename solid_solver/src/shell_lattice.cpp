#include "lbmlsm/solid/shell_lattice.hpp"

#include <cmath>
#include <numbers>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm::solid {

std::vector<Eigen::Vector3i> spherical_shell_sites(double middle_radius, double thickness) {
  const double R = middle_radius;
  const double h = thickness;
  LBMLSM_CHECK(std::isfinite(R) && R > 0.0,
               "spherical shell: middle radius R = " << R << " must be positive and finite");
  LBMLSM_CHECK(std::isfinite(h) && h > 0.0 && h < 2.0 * R,
               "spherical shell: thickness h = " << h << " must satisfy 0 < h < 2R = " << 2.0 * R
                                                 << " (inner radius b = R - h/2 = " << R - h / 2.0
                                                 << ")");
  LBMLSM_CHECK(R + h / 2.0 < 1.0e4, "spherical shell: outer radius R + h/2 = "
                                        << R + h / 2.0 << " is too large for the lattice");
  const double b = R - h / 2.0;
  const double a = R + h / 2.0;
  // Compare squared radii: |r|² = i² + j² + k² is an exact integer, so the membership test is
  // free of square-root rounding and the set is exactly symmetric. b > 0, so b ≤ |r| ⇔ b² ≤ |r|².
  const double b2 = b * b;
  const double a2 = a * a;
  const int n = static_cast<int>(std::ceil(a));

  std::vector<Eigen::Vector3i> sites;
  // Shell volume (4π/3)(a³ − b³) = 4πR²h(1 + h²/12R²) nodes, reserved with a little slack.
  sites.reserve(static_cast<std::size_t>(4.0 * std::numbers::pi / 3.0 * (a2 * a - b2 * b) * 1.1) +
                64);
  for (int i = -n; i <= n; ++i) {
    for (int j = -n; j <= n; ++j) {
      for (int k = -n; k <= n; ++k) {
        const double r2 = static_cast<double>(i * i + j * j + k * k);
        if (r2 >= b2 && r2 < a2) sites.emplace_back(i, j, k);
      }
    }
  }
  return sites;
}

}  // namespace lbmlsm::solid
