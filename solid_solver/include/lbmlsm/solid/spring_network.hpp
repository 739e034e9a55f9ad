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
#include <limits>
#include <vector>

#include "lbmlsm/solid/node_arrays.hpp"

namespace lbmlsm::solid {

class WallForce;

/// The wall term of SpringNetwork::velocity_verlet (paper Eqs. 18–19; LatticeSpringSolver owns
/// the arrays). The wall force depends on the position (and, Eq. 19, the velocity), so it is
/// evaluated at every velocity-Verlet step, unlike the external forces held over a coupling
/// step; it is evaluated only on the nodes of the planes flagged in plane_near (the wall acts on
/// the few nodes with r_x near it), and force_x must be 0 on all other nodes.
struct WallSweep {
  const WallForce* wall = nullptr;
  double* force_x = nullptr;                 ///< node_count(): F_x,wall at the current positions
  const std::uint8_t* plane_near = nullptr;  ///< plane_count(): evaluate the wall on this plane
  double* plane_min_x = nullptr;             ///< plane_count(): on return, min r_x of each plane
};

/// What SpringNetwork::velocity_verlet hands out at the end of its last step besides the state,
/// from the sweep that has the final bonds and nodes at hand (no pass over the state of its
/// own): each node's Eq. (8) energy, and the final positions and velocities of a sorted node
/// subset (the coupling interface) gathered node-major.
struct StepOutputs {
  /// If non-null: resized to node_count(), each node's energy (see elastic_energy()).
  std::vector<double>* node_energy = nullptr;
  /// If non-null: m = gather_plane_first[plane_count()] nodes in increasing order;
  /// gather_plane_first (plane_count() + 1 entries): the first k with gather_ids[k] >=
  /// plane_begin(q) (SpringNetwork::plane_ranges).
  const std::int64_t* gather_ids = nullptr;
  const std::size_t* gather_plane_first = nullptr;
  /// 3m values each, written [x0, y0, z0, x1, ...] for gather_ids[0], [1], ...
  double* gather_positions = nullptr;
  double* gather_velocities = nullptr;
  /// If non-null (with node_energy): per block b of `sum_block` nodes ([b B, (b + 1) B)), the
  /// sums that observables need of the final state, each added in node order from 0:
  /// node_block_sums[8b + c] = Σ x, y, z, v_x, v_y, v_z, |v|² (v_x² + v_y² + v_z²), e (the node
  /// energy), c = 0..7; block_done[b] = 1 if the sweep formed block b, 0 if not (a block whose
  /// nodes two threads sweep, or without the plane sweep), for the caller to form itself.
  /// (LatticeSpringSolver::observables: the same sums, in the same order, as its own pass.)
  double* node_block_sums = nullptr;
  std::uint8_t* block_done = nullptr;
  std::size_t sum_block = 0;
};

/// A lattice spring network built from a set of simple-cubic lattice sites.
///
/// Storage: neighbour table with kSlots = 18 fixed slots per node (6 {100} + 12 {110}
/// directions, see slot_offsets()), slot-major (all nodes' slot-0 neighbours, then slot 1, ...).
/// An absent neighbour is stored as the node itself. The table serves the energy, stress,
/// dynamical-matrix and reference force kernels.
///
/// The hot force kernel (compute_spring_forces, velocity_verlet) does not use the table: when the
/// node order is sorted by the x coordinate of the sites (as spherical_shell_sites() and every
/// lexicographic site list are), the nodes form x = const "planes" of contiguous indices, and
/// the bonds of each plane are stored as *bond runs*: maximal sequences of bonds (i + l, j + l),
/// l < length, of one slot, i.e. contiguous (unaligned) vector loads on both ends. Each spring is
/// evaluated once (even slots only) and added to one end and subtracted from the other in a fixed
/// order, planes swept in increasing x with a carry buffer for the next plane; OpenMP threads take
/// contiguous ranges of planes and recompute the carry into their first plane, so every node's
/// force is the same sum in the same order for any thread count (bit for bit). Networks whose
/// node order is not sorted by x fall back to the reference kernel (same forces to round-off).
/// Reductions use fixed blocks, so every result is bit-for-bit independent of the thread count.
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

  /// Per-node stiffness scales s_i (docs/scenarios.md, `shell.surface_correction`): the spring
  /// i–j then has the constant k_ij = k (s_i + s_j)/2 instead of k, in every kernel (forces,
  /// Verlet, energy, stress, dynamical matrix, ω_max bounds). Symmetric per spring, so Newton's
  /// third law and energy conservation hold as before; Σ_bonds k_ij e_ij = Σ_i s_i W_i for any
  /// per-bond energies e_ij, W_i = ½ Σ_{j} k e_ij the node's half-bond energy. Scales of 1 give
  /// the same forces to round-off (the uniform network does not store scales: bit for bit the
  /// paper's model). Throws lbmlsm::Error unless there are node_count() positive finite scales.
  void set_stiffness_scales(const std::vector<double>& scales);
  /// The scales set by set_stiffness_scales (empty: the paper's uniform k).
  const std::vector<double>& stiffness_scales() const { return scales_; }
  /// Spring constant of the bond of node in slot (k_ij; k for the uniform network). The bond
  /// must be present (neighbour(node, slot) != node).
  double bond_constant(std::size_t node, int slot) const {
    if (half_constants_.empty()) return spring_constant_;
    return half_constants_[node] + half_constants_[static_cast<std::size_t>(neighbour(node, slot))];
  }

  /// Spring forces, Eq. (9): F_i = Σ_j k (|r_ij| − |r_ij⁰|)/|r_ij| (r_j − r_i), summed over the
  /// {100} and {110} springs of node i. Overwrites forces (resized to node_count() if needed).
  /// The fast plane-sweep kernel (see the class comment), bit-for-bit the forces that
  /// velocity_verlet() computes; equal to reference_spring_forces() to summation round-off.
  void compute_spring_forces(const NodeArrays& positions, NodeArrays& forces) const;

  /// The plain reference kernel of Eq. (9) (the original one, kept for tests, waLBerla style):
  /// each node gathers its 18 slots in slot order through the neighbour table, every spring is
  /// evaluated from both ends. Each bond force has the same bits as in compute_spring_forces();
  /// only the order of the per-node sums differs.
  void reference_spring_forces(const NodeArrays& positions, NodeArrays& forces) const;

  /// True if the node order is sorted by site x, so the fast plane-sweep kernels apply
  /// (otherwise compute_spring_forces and velocity_verlet use the reference kernel).
  bool plane_sweep() const { return sweepable_; }
  /// Node planes: the x = const site planes of the sweep (one plane of all nodes if the node
  /// order is not sorted by x). Plane q holds the nodes [plane_begin(q), plane_begin(q + 1)).
  std::size_t plane_count() const { return sweepable_ ? plane_begin_.size() - 1 : 1; }
  /// First node of plane q (q ≤ plane_count(); plane_begin(plane_count()) = node_count()).
  std::size_t plane_begin(std::size_t q) const {
    return sweepable_ ? plane_begin_[q] : (q == 0 ? 0 : node_count_);
  }

  /// `substeps` velocity-Verlet steps (Eq. 11) of Δt = dt for nodes of mass M = node_mass()
  /// under spring plus external forces, with the force pass fused with the position and velocity
  /// updates (one sweep over the nodes per step, leapfrog form: the two half kicks between two
  /// force evaluations are one kick of Δt). On entry spring_forces must be the spring forces at
  /// the entry positions; on return positions and velocities are at t + substeps·Δt,
  /// spring_forces = F(positions) (bit for bit compute_spring_forces) and, if accelerations is
  /// not null, *accelerations = (spring_forces + external_forces)/M (null: not stored, which
  /// saves writing 3 doubles per node; the path without the plane sweep needs the array).
  /// Algebraically identical to the textbook velocity Verlet
  /// (r += vΔt + ½aΔt², v += ½aΔt, a = F/M, v += ½aΔt), equal to it to round-off.
  ///
  /// With a wall (wall non-null): the wall force (x only) joins the spring and external forces
  /// in every kick. On entry wall->force_x must be the wall force at the entry positions; at each
  /// step it is re-evaluated on the flagged planes at r(t + Δt) with the half-step velocity
  /// v(t + Δt/2) (the velocity that decides Eq. 19's switch, see wall_force.hpp), and on return
  /// accelerations include it and plane_min_x holds the planes' minimum r_x. Without a wall the
  /// code path is the wall-free one, instruction for instruction.
  ///
  /// With outputs (StepOutputs): on return outputs->node_energy holds each node's Eq. (8)
  /// energy at the final positions, bit for bit what elastic_energy() sums (sum_node_energies()
  /// of it is elastic_energy(positions)), and the gather arrays the final positions and
  /// velocities of the gathered nodes, and node_block_sums the observables' first sums. The last
  /// step's sweep computes them from the bond lengths
  /// of its force evaluation and the nodes it has just updated, so they cost no pass of their own.
  void velocity_verlet(NodeArrays& positions, NodeArrays& velocities, NodeArrays* accelerations,
                       NodeArrays& spring_forces, const NodeArrays& external_forces, double dt,
                       int substeps, const WallSweep* wall = nullptr,
                       const StepOutputs* outputs = nullptr) const;
  /// StepOutputs::gather_plane_first for the sorted nodes `ids`: plane_count() + 1 entries.
  /// Throws lbmlsm::Error unless ids are increasing node indices.
  std::vector<std::size_t> plane_ranges(const std::vector<std::int64_t>& ids) const;

  /// Elastic energy, Eq. (8) summed over nodes with each spring counted once:
  /// Σ_bonds (k/2)(|r_ij| − |r_ij⁰|)². Node i's energy is the sum over its even slots, in slot
  /// order, of ½k_ij(|r_ij| − |r_ij⁰|)²; the nodes are summed by sum_node_energies().
  double elastic_energy(const NodeArrays& positions) const;
  /// Σ_i node_energy[i] (node_count() entries) in fixed blocks: the result does not depend on
  /// the thread count (deterministic_sum.hpp).
  double sum_node_energies(const std::vector<double>& node_energy) const;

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

  /// Rigorous upper bound on the largest eigenvalue of D = K/M from the infinite lattice:
  /// 12 k_max/M, k_max the largest spring constant (k, or k max_i s_i with stiffness scales).
  /// Proof: uᵀKu = Σ_bonds k_ij (n_ij·(u_i − u_j))² ≤ k_max Σ_bonds (n_ij·(u_i − u_j))², and the
  /// last sum is the quadratic form of the infinite {100}+{110} lattice (k = 1) for u extended
  /// by zero, minus the non-negative terms of the bonds the network lacks; that form's largest
  /// eigenvalue is 12 (the longitudinal mode at q = (π, 0, 0)). Tighter than Gershgorin (16k/M
  /// for a full node) and, for a large network, within the finite-size deficit of the true value.
  double lattice_max_eigenvalue() const;

  /// Estimate of the largest eigenvalue of D = K/M (ω_max²) by `iterations` Lanczos steps from a
  /// deterministic pseudo-random start vector (no reorthogonalisation: the extreme Ritz value is
  /// unaffected by the loss of orthogonality). The Ritz value never exceeds the true maximum,
  /// which for a finite network is itself below the infinite-lattice value 12k/M (the maximum of
  /// the {100}+{110} dynamical matrix, reached for the longitudinal mode at q = (π, 0, 0)).
  ///
  /// stop_at: return as soon as the largest Ritz value reaches it (checked every few
  /// iterations). The extreme Ritz value only grows with further iterations (Cauchy interlacing
  /// of the nested tridiagonal matrices), so a caller that only needs to know whether the
  /// maximum exceeds stop_at gets the same answer for a fraction of the cost: check_stability()
  /// stops once 1.02 × the estimate reaches the rigorous bound, which then decides.
  /// iterations_used (optional): the Lanczos steps taken.
  double estimate_max_eigenvalue(int iterations = 300,
                                 double stop_at = std::numeric_limits<double>::infinity(),
                                 int* iterations_used = nullptr) const;

 private:
  /// out = D u; if block_dots is non-null, block_dots[b] = Σ_{i in force block b} u_i·out_i.
  void dynamical_matrix_kernel(const NodeArrays& u, NodeArrays& out, double* block_dots) const;

  /// Bonds (i + l, j + l) for l < length, all of one even slot (so j + l is the positive-direction
  /// neighbour of i + l).
  struct BondRun {
    std::int32_t i, j, length, slot;
  };
  template <bool kWall>
  void velocity_verlet_steps(NodeArrays& positions, NodeArrays& velocities,
                             NodeArrays* accelerations, NodeArrays& spring_forces,
                             const NodeArrays& external_forces, double dt, int substeps,
                             const WallSweep& wall, double* node_energy,
                             const StepOutputs& gather) const;
  /// e[i] = node i's Eq. (8) energy (see elastic_energy()), node_count() entries.
  void fill_node_energies(const NodeArrays& positions, double* e) const;
  /// Threads' plane ranges: thread t sweeps planes [bounds[t], bounds[t + 1]).
  std::vector<std::size_t> plane_partition(int threads) const;
  /// Sweeps planes [q_begin, q_end): for each plane, prepare(q), then its forces in `force`
  /// (plane-local, 3 components of stride `stride`), then finish(q, fx, fy, fz). carry must hold the carry into
  /// plane q_begin (see carry_into()); `next` is scratch of the same size. With kEnergy, also
  /// node_energy[i] for the planes' nodes (Eq. 8, as fill_node_energies), through
  /// energy_factors (18 plane-local rows of `stride`).
  template <bool kScaled, bool kEnergy, class Prepare, class Finish>
  void sweep_planes(const NodeArrays& positions, std::size_t q_begin, std::size_t q_end,
                    double* carry, double* next, std::size_t stride, Prepare&& prepare,
                    Finish&& finish,
                    double* energy_factors, double* node_energy) const;
  /// carry = minus the forces of the springs from plane q − 1 into plane q (zero for q = 0), in
  /// the order the sweep accumulates them.
  void carry_into(const NodeArrays& positions, std::size_t q, double* carry,
                  std::size_t stride) const;

  std::size_t node_count_ = 0;
  std::size_t bond_count_ = 0;
  double young_modulus_ = 0.0;
  double density_ = 0.0;
  double spring_constant_ = 0.0;
  double node_mass_ = 0.0;
  Eigen::Vector3d origin_ = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3i> sites_;
  NodeArrays reference_;
  /// Optional per-node scales s_i and half constants k s_i / 2 (empty: uniform k).
  std::vector<double> scales_;
  std::vector<double> half_constants_;
  /// kSlots entries per node, slot-major ([slot][node]); absent bonds point back at the node.
  std::vector<std::int32_t> neighbours_;
  /// Plane-sweep structure (only if sweepable_): plane q holds nodes [plane_begin_[q],
  /// plane_begin_[q + 1]); its in-plane bond runs are runs_[run_begin_[2q] .. run_begin_[2q+1])
  /// and its runs into plane q + 1 are runs_[run_begin_[2q+1] .. run_begin_[2q+2]).
  bool sweepable_ = false;
  std::vector<std::size_t> plane_begin_;
  std::vector<std::size_t> run_begin_;
  std::vector<BondRun> runs_;
  std::size_t max_plane_nodes_ = 0;
  /// Bit m of node i: i has the bond of even slot 2m (the sweep's node energies skip the others).
  std::vector<std::uint16_t> even_bond_mask_;
  /// Scratch of elastic_energy(): each node's energy (node_count() entries once used).
  mutable std::vector<double> node_energy_;
};

}  // namespace lbmlsm::solid
