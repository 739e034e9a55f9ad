#pragma once
/// @file shell_lattice.hpp
/// The simple-cubic lattice sites that make up the paper's elastic spherical shell
/// (Sec. III A: middle radius R, thickness h; Appendix B: inner radius b = R − h/2, outer
/// radius a = R + h/2).
#include <Eigen/Core>
#include <vector>

namespace lbmlsm::solid {

/// Simple-cubic lattice offsets (i, j, k) (lattice spacing Δx = 1, measured from the shell
/// centre, which is itself a lattice site) with b ≤ |(i, j, k)| < a, where b = R − h/2 and
/// a = R + h/2. The order is lexicographic in (i, j, k), so the result is deterministic and the
/// set is invariant under the cubic symmetry group (x → −x, axis permutations).
/// Throws lbmlsm::Error unless R > 0 and 0 < h < 2R (both finite).
/// The node count approximates the shell volume (4π/3)(a³ − b³) = 4πR²h(1 + h²/(12R²)).
std::vector<Eigen::Vector3i> spherical_shell_sites(double middle_radius, double thickness);

}  // namespace lbmlsm::solid
