#include "lbmlsm/solid/equivalent_strain.hpp"

#include <cmath>
#include <cstdint>
#include <limits>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm::solid {

EquivalentStrain::EquivalentStrain(const SpringNetwork& network)
    : network_(network), inverse_(network.node_count()), fitted_(network.node_count(), 0) {
  const auto& offsets = SpringNetwork::slot_offsets();
  const std::size_t n = network.node_count();
  for (std::size_t i = 0; i < n; ++i) {
    // G = Σ_j D_j D_jᵀ over the node's bonds. The reference bond vectors are the lattice
    // offsets of the slots (X = origin + site), so G is an integer matrix and its determinant
    // and adjugate are exact: "the bonds span 3-D space" is the exact test det G ≠ 0.
    std::int64_t g[3][3] = {};
    for (int s = 0; s < SpringNetwork::kSlots; ++s) {
      if (network.neighbour(i, s) == static_cast<std::int32_t>(i)) continue;  // absent bond
      const Eigen::Vector3i& D = offsets[static_cast<std::size_t>(s)];
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) g[a][b] += D[a] * D[b];
    }
    // Adjugate of the symmetric G (cofactors), then det = row 0 · cofactor column 0.
    const std::int64_t cxx = g[1][1] * g[2][2] - g[1][2] * g[2][1];
    const std::int64_t cyy = g[0][0] * g[2][2] - g[0][2] * g[2][0];
    const std::int64_t czz = g[0][0] * g[1][1] - g[0][1] * g[1][0];
    const std::int64_t cxy = g[0][2] * g[2][1] - g[0][1] * g[2][2];
    const std::int64_t cxz = g[0][1] * g[1][2] - g[0][2] * g[1][1];
    const std::int64_t cyz = g[0][2] * g[1][0] - g[0][0] * g[1][2];
    const std::int64_t det = g[0][0] * cxx + g[0][1] * cxy + g[0][2] * cxz;
    if (det == 0) {
      inverse_[i].fill(std::numeric_limits<double>::quiet_NaN());
      ++degenerate_count_;
      continue;
    }
    LBMLSM_ASSERT(det > 0);  // G is a Gram matrix: positive semi-definite
    const double d = static_cast<double>(det);
    inverse_[i] = {cxx / d, cyy / d, czz / d, cxy / d, cxz / d, cyz / d};
    fitted_[i] = 1;
  }
}

Eigen::Matrix3d EquivalentStrain::deformation_gradient(const NodeArrays& positions,
                                                       std::size_t i) const {
  LBMLSM_ASSERT(positions.size() == node_count() && i < node_count());
  const auto& offsets = SpringNetwork::slot_offsets();
  // B = Σ_j d_j D_jᵀ, d_j = x_j − x_i, D_j = X_j − X_i (the slot's lattice offset).
  Eigen::Matrix3d B = Eigen::Matrix3d::Zero();
  const Eigen::Vector3d xi(positions.x[i], positions.y[i], positions.z[i]);
  for (int s = 0; s < SpringNetwork::kSlots; ++s) {
    const auto j = static_cast<std::size_t>(network_.neighbour(i, s));
    if (j == i) continue;
    const Eigen::Vector3d d = Eigen::Vector3d(positions.x[j], positions.y[j], positions.z[j]) - xi;
    B += d * offsets[static_cast<std::size_t>(s)].cast<double>().transpose();
  }
  const auto& g = inverse_[i];
  Eigen::Matrix3d inverse;
  inverse << g[0], g[3], g[4],  //
      g[3], g[1], g[5],         //
      g[4], g[5], g[2];
  return B * inverse;  // F = B G⁻¹ (normal equations of the least-squares fit)
}

Eigen::Matrix3d EquivalentStrain::strain(const NodeArrays& positions, std::size_t node) const {
  const Eigen::Matrix3d F = deformation_gradient(positions, node);
  return 0.5 * (F.transpose() * F - Eigen::Matrix3d::Identity());
}

void EquivalentStrain::compute(const NodeArrays& positions, std::vector<double>& u_eq) const {
  LBMLSM_CHECK(positions.size() == node_count(), "equivalent strain: " << positions.size()
                                                     << " positions for " << node_count()
                                                     << " nodes");
  const std::size_t n = node_count();
  u_eq.resize(n);
  const auto count = static_cast<std::int64_t>(n);
#pragma omp parallel for schedule(static) if (n >= SpringNetwork::kMinParallelNodes)
  for (std::int64_t k = 0; k < count; ++k) {
    const auto i = static_cast<std::size_t>(k);
    if (!fitted_[i]) {
      u_eq[i] = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    const Eigen::Matrix3d u = strain(positions, i);
    // Sec. III B: u_eq = √(2/3 u_ij u_ij), the full contraction as the paper writes it.
    u_eq[i] = std::sqrt(2.0 / 3.0 * u.squaredNorm());
  }
}

}  // namespace lbmlsm::solid
