#include "lbmlsm/solid/surface_correction.hpp"

#include <cmath>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm::solid {

double membrane_stiffness(const SpringNetwork& network, std::size_t node,
                          const Eigen::Vector3d& unit_normal) {
  double t = 0.0;
  const auto& offsets = SpringNetwork::slot_offsets();
  for (int s = 0; s < SpringNetwork::kSlots; ++s) {
    if (network.neighbour(node, s) == static_cast<std::int32_t>(node)) continue;
    const Eigen::Vector3d d = offsets[s].cast<double>();
    const double l2 = d.squaredNorm();
    const double c = d.dot(unit_normal);                // l (n·ν̂)
    const double tangential = 1.0 - c * c / l2;         // n·P·n = 1 − (n·ν̂)²
    t += l2 * tangential * tangential;
  }
  return t;
}

std::vector<double> membrane_stiffness_scales(const SpringNetwork& network,
                                              const Eigen::Vector3d& center) {
  const NodeArrays& X = network.reference_positions();
  std::vector<double> scales(network.node_count(), 1.0);
  for (std::size_t i = 0; i < scales.size(); ++i) {
    const Eigen::Vector3d r = Eigen::Vector3d(X.x[i], X.y[i], X.z[i]) - center;
    const double norm = r.norm();
    LBMLSM_CHECK(norm > 0.0, "membrane surface correction: node " << i
                                                                   << " sits at the shell centre");
    const double t = membrane_stiffness(network, i, r / norm);
    // T ≤ T_bulk (a subset of the 18 non-negative terms); the tiny floor treats a node whose
    // springs are all (numerically) along the normal as having no membrane stiffness.
    if (t > 1e-12 * kBulkMembraneStiffness) scales[i] = kBulkMembraneStiffness / t;
  }
  return scales;
}

}  // namespace lbmlsm::solid
