#pragma once
/// @file surface_correction.hpp
/// The membrane surface correction of the lattice spring shell (option
/// `shell { surface_correction: MEMBRANE }`, docs/scenarios.md): per-node stiffness scales that
/// give every node of a curved, staircase-cut shell the bulk membrane stiffness.
///
/// Why: a shell cut from the simple-cubic lattice (b ≤ |X − C| < a) has staircase surfaces
/// whose nodes lack springs, so the network is softer than the continuum (docs/validation.md,
/// Fig. 3: −2.5 % at R = 50, h = 10, −15 % at h = 2). The node count already matches the
/// continuum volume (one node per Δx³), so the mass is right; what is missing is stiffness.
///
/// Derivation (Cauchy–Born, no fit to any frequency): under a homogeneous strain ε a spring of
/// rest vector l n stores (k/2)(l n·ε·n)², and half of it belongs to each end, so node i holds
/// W_i(ε) = (k/4) Σ_{its springs} l² (n·ε·n)². The breathing mode of a shell is a membrane
/// state: an equibiaxial strain in the plane tangential to the local normal ν̂ = (X − C)/|X − C|,
/// ε = ε P with P = I − ν̂ν̂. The membrane stiffness of node i is therefore
///   T_i = Σ_{springs of i} l² (n·P·n)² = Σ l² (1 − (n·ν̂)²)²,
/// and a bulk node (all 18 springs) has T_bulk = 16 for every ν̂ (the network is isotropic:
/// C11 − C12 = 2 C44; P:C:P = 2(λ + μ)·2 = 8k = (k/2) T_bulk). With k_ij = k (s_i + s_j)/2
/// the network's energy is exactly Σ_i s_i W_i (SpringNetwork::set_stiffness_scales), so
///   s_i = T_bulk / T_i
/// makes the membrane energy of every node, and hence of the shell, N × the bulk value,
/// i.e. the continuum's ½ ε:C:ε = 2(λ + μ)e² = 4ke² (λ = μ = k) over the shell's volume
/// (N Δx³ ≈ 4πR²h). Only the affine (Cauchy–Born) energy is restored: the non-affine
/// relaxation of the under-coordinated nodes still softens the network a little. A node with all its springs
/// (and every node of a flat (100) face's interior layers) gets s = 1; the paper's model is
/// the case s ≡ 1. The correction changes neither the node set, nor the masses, nor the
/// number of springs: the same cost per step (one extra load per node pair in the force loop).
#include <Eigen/Core>
#include <vector>

#include "lbmlsm/solid/spring_network.hpp"

namespace lbmlsm::solid {

/// Membrane stiffness T = Σ l² (1 − (n·ν̂)²)² of the springs present at node (see the file
/// comment); unit_normal must be a unit vector.
double membrane_stiffness(const SpringNetwork& network, std::size_t node,
                          const Eigen::Vector3d& unit_normal);

/// T of a node with all 18 springs: 16 for any unit normal.
constexpr double kBulkMembraneStiffness = 16.0;

/// The scales s_i = T_bulk / T_i of every node of a shell centred at `center` (normal
/// ν̂ = (X_i − C)/|X_i − C| from the reference positions). A node without membrane stiffness
/// (T_i = 0: no springs, or springs only along ν̂) keeps s = 1: it has none to restore.
/// Throws lbmlsm::Error if a node sits at the centre (no normal).
std::vector<double> membrane_stiffness_scales(const SpringNetwork& network,
                                              const Eigen::Vector3d& center);

}  // namespace lbmlsm::solid
