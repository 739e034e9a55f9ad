#pragma once
/// @file spring_network.hpp
/// The Hookean lattice spring network of Buxton et al., PRE 71, 056707 (2005), Sec. II B:
/// mass points on a simple-cubic lattice (Δx = 1) joined by harmonic springs along every {100}
/// and {110} bond, all with the same spring constant k. For small deformations this network is
/// a linear-elastic, isotropic solid with Young's modulus E = 5k/(2Δx) and Poisson's ratio
/// ν = 1/4 (C11 = 3k, C12 = C44 = k), so k = 2E/5; the node mass is M = ρ_s Δx³.
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "lbmlsm/solid/node_arrays.hpp"

namespace lbmlsm::solid {

/// A lattice spring network built from a set of simple-cubic lattice sites.
///
/// Storage: neighbour table with kSlots = 18 fixed slots per node (6 {100} + 12 {110}
/// directions, see slot_offsets()), slot-major (all nodes' slot-0 neighbours, then slot 1, ...)
/// so that the force kernel's inner loop over nodes vectorises. An absent neighbour is stored as
/// the node itself, so its bond vector is exactly zero and contributes exactly zero force: the
/// force kernel needs no branch. All per-node loops run as OpenMP `parallel for schedule(static)`;
/// forces are gathered per node (no atomic scatter) and reductions use fixed blocks, so every
/// result is bit-for-bit independent of the thread count.
class SpringNetwork {
 public:
  /// Neighbour slots per node: 6 {100} bonds followed by 12 {110} bonds.
  static constexpr int kSlots = 18;
  /// Slots [0, kNearestSlots) are the {100} bonds (rest length Δx), the others {110} (√2 Δx).
  static constexpr int kNearestSlots = 6;
  /// Networks with fewer nodes run their per-node loops on one thread: the work (≲ 10 µs per
  /// loop) is then smaller than an OpenMP fork/join, which on a loaded machine can cost a
  /// scheduler time slice. Results do not depend on it (every loop is thread-count independent).
  static constexpr std::size_t kMinParallelNodes = 4096;

  /// Lattice offsets of the 18 slots. Slots come in opposite pairs (2m, 2m+1); the even slot of
  /// each pair is the lexicographically positive direction, so "even slots only" visits every
  /// bond exactly once.
  static const std::array<Eigen::Vector3i, kSlots>& slot_offsets();

  /// Builds the network: node n sits at origin + sites[n] (node order = site order), and a
  /// spring joins every pair of sites that differ by a {100} or {110} offset.
  /// young_modulus E and density ρ_s (lattice units) give k = 2E/5 and M = ρ_s.
  /// Throws lbmlsm::Error for E ≤ 0, ρ_s ≤ 0, no sites or duplicate sites.
  SpringNetwork(const std::vector<Eigen::Vector3i>& sites, const Eigen::Vector3d& origin,
                double young_modulus, double density);

  /// Number of nodes (mass points).
  std::size_t node_count() const { return node_count_; }
  /// Number of springs (each {100} or {110} bond counted once).
  std::size_t bond_count() const { return bond_count_; }
  /// Spring constant k = 2E/5 (Sec. II B: E = 5k/2Δx with Δx = 1).
  double spring_constant() const { return spring_constant_; }
  /// Node mass M = ρ_s Δx³.
  double node_mass() const { return node_mass_; }
  /// Young's modulus E the network was built for.
  double young_modulus() const { return young_modulus_; }
  /// Solid density ρ_s the network was built for.
  double density() const { return density_; }
  /// Equilibrium positions X_n = origin + site_n (every spring at its rest length).
  const NodeArrays& reference_positions() const { return reference_; }
  /// The lattice sites the network was built from (node order).
  const std::vector<Eigen::Vector3i>& sites() const { return sites_; }
  /// The origin added to every site.
  const Eigen::Vector3d& origin() const { return origin_; }
  /// Neighbour of node in the given slot, or node itself if that bond is absent.
  std::int32_t neighbour(std::size_t node, int slot) const {
    return neighbours_[static_cast<std::size_t>(slot) * node_count_ + node];
  }
  /// Number of springs attached to node (18 for a node with all neighbours present).
  int coordination(std::size_t node) const;

  /// Spring forces, Eq. (9): F_i = Σ_j k (|r_ij| − |r_ij⁰|)/|r_ij| (r_j − r_i), summed over the
  /// {100} and {110} springs of node i. Overwrites forces (resized to node_count() if needed;
  /// no allocation once it has the right size). This is the hot kernel.
  void compute_spring_forces(const NodeArrays& positions, NodeArrays& forces) const;

  /// Elastic energy, Eq. (8) summed over nodes with each spring counted once:
  /// Σ_bonds (k/2)(|r_ij| − |r_ij⁰|)².
  double elastic_energy(const NodeArrays& positions) const;

  /// Virial (Irving–Kirkwood / LAMMPS stress-per-atom) stress of one node, tension positive:
  /// σ_i = (1 / 2Δx³) Σ_j k (|r_ij| − |r_ij⁰|)/|r_ij| r_ij ⊗ r_ij. For a node with all 18 bonds
  /// under a uniform strain this equals the continuum stress of the network.
  Eigen::Matrix3d node_stress(const NodeArrays& positions, std::size_t node) const;

  /// Applies the dynamical matrix D = K/M, the stiffness matrix of Eq. (8) linearised about the
  /// reference configuration, divided by the node mass: out_i = (k/M) Σ_j n_ij (n_ij·(u_i − u_j))
  /// with n_ij the unit reference bond direction. Its eigenvalues are the squared angular
  /// frequencies ω² of the small-amplitude normal modes.
  void apply_dynamical_matrix(const NodeArrays& u, NodeArrays& out) const;

  /// Rigorous upper bound on the largest eigenvalue of D = K/M (i.e. on ω_max²) from Gershgorin's
  /// circle theorem: max over rows of |D_rr| + Σ_{c≠r} |D_rc|. For a node with all 18 bonds the
  /// row sum is 16k/M, versus the true infinite-lattice maximum 12k/M.
  double gershgorin_max_eigenvalue() const;

  /// Estimate of the largest eigenvalue of D = K/M (ω_max²) by `iterations` Lanczos steps from a
  /// deterministic pseudo-random start vector (no reorthogonalisation: the extreme Ritz value is
  /// unaffected by the loss of orthogonality). The Ritz value never exceeds the true maximum,
  /// which for a finite network is itself below the infinite-lattice value 12k/M (the maximum of
  /// the {100}+{110} dynamical matrix, reached for the longitudinal mode at q = (π, 0, 0)).
  double estimate_max_eigenvalue(int iterations = 300) const;

 private:
  /// out = D u; if block_dots is non-null, block_dots[b] = Σ_{i in force block b} u_i·out_i.
  void dynamical_matrix_kernel(const NodeArrays& u, NodeArrays& out, double* block_dots) const;

  std::size_t node_count_ = 0;
  std::size_t bond_count_ = 0;
  double young_modulus_ = 0.0;
  double density_ = 0.0;
  double spring_constant_ = 0.0;
  double node_mass_ = 0.0;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3i> sites_;
  NodeArrays reference_;
  /// kSlots entries per node, slot-major ([slot][node]); absent bonds point back at the node.
  std::vector<std::int32_t> neighbours_;
};

}  // namespace lbmlsm::solid
