#pragma once
/// @file equivalent_strain.hpp
/// The equivalent strain of paper Sec. III B (the colour of the shell in Figs. 7 and 10),
/// u_eq = √(2/3 u_ij u_ij), per lattice-spring node.
///
/// The LSM has no strain field, only node positions, so u_ij is reconstructed per node i from a
/// least-squares fit of the deformation gradient F over its bonded neighbours j (its {100} and
/// {110} springs, Sec. II B):
///
///   min_F Σ_j |d_j − F D_j|²,  d_j = x_j − x_i (current),  D_j = X_j − X_i (reference)
///   ⇒  F = (Σ_j d_j D_jᵀ) G⁻¹,  G = Σ_j D_j D_jᵀ,
///
/// exact for any affine deformation x = A X + b (then d_j = A D_j and F = A) whatever bonds the
/// node has. G depends only on the reference configuration, so its inverse is computed once.
///
/// Strain tensor: the Green–Lagrange strain u = ½(FᵀF − I). It is the linear-elastic strain of
/// the paper to first order in the displacement gradient (the difference is ½ ∇uᵀ∇u, O(u_eq²),
/// ~1e-4 at the paper's strains of ~1e-2), and unlike the small strain ½(F + Fᵀ) − I it is
/// exactly zero for a rigid rotation (the small strain gives 1 − cos θ ≈ θ²/2 per in-plane
/// diagonal entry, i.e. u_eq = (2/√3)(1 − cos θ) for a rotation by θ). It is also what the
/// springs feel: a bond D stretched to F D has |F D|² − |D|² = 2 Dᵀ u D.
///
/// u_ij u_ij is the full contraction, volumetric part included, exactly as the paper writes it
/// (the von Mises form √(2/3 e_ij e_ij) with the deviator e = u − (tr u/3) I would equal
/// √(u_eq² − (2/9)(tr u)²)). A uniaxial stretch ε gives u_eq = √(2/3) |ε + ε²/2|, a pure
/// dilatation F = (1 + ε)I gives u_eq = √2 |ε + ε²/2|.
///
/// A node whose bond vectors do not span 3-D space (G singular) has no fitted F: its u_eq is
/// NaN. That happens only in shells thinner than two lattice spacings (R = 8, h = 1: 54 of 762
/// nodes; R = 50, h = 1.8: 78 nodes); every node of every shell with h ≥ 2 is fitted (checked for
/// R = 4 … 50, h = 2 … 10; the unit tests check the CI shells and the paper's R = 50, h = 10).
#include <array>
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "lbmlsm/solid/node_arrays.hpp"
#include "lbmlsm/solid/spring_network.hpp"

namespace lbmlsm::solid {

/// Per-node deformation gradient, Green–Lagrange strain and equivalent strain of a
/// SpringNetwork's nodes. Keeps a reference to the network, which must outlive it.
class EquivalentStrain {
 public:
  /// Precomputes G⁻¹ for every node from the network's bonds (reference configuration).
  explicit EquivalentStrain(const SpringNetwork& network);

  /// Number of nodes (= the network's).
  std::size_t node_count() const { return inverse_.size(); }
  /// Nodes whose bond vectors do not span 3-D space (no fit; u_eq = NaN).
  std::size_t degenerate_node_count() const { return degenerate_count_; }
  /// True if node's bond vectors span 3-D space, so F is fitted.
  bool fitted(std::size_t node) const { return fitted_[node] != 0; }

  /// The least-squares deformation gradient F of node (NaN entries if !fitted(node)).
  Eigen::Matrix3d deformation_gradient(const NodeArrays& positions, std::size_t node) const;
  /// The Green–Lagrange strain ½(FᵀF − I) of node.
  Eigen::Matrix3d strain(const NodeArrays& positions, std::size_t node) const;
  /// u_eq = √(2/3 u_ij u_ij) of every node into u_eq (resized to node_count()). OpenMP over
  /// nodes with per-node work only, so the result is the same for any thread count.
  void compute(const NodeArrays& positions, std::vector<double>& u_eq) const;

 private:
  const SpringNetwork& network_;
  /// G⁻¹ per node, symmetric: xx, yy, zz, xy, xz, yz.
  std::vector<std::array<double, 6>> inverse_;
  std::vector<unsigned char> fitted_;
  std::size_t degenerate_count_ = 0;
};

}  // namespace lbmlsm::solid
