#pragma once
/// @file shell_coupling.hpp
/// The fluid side of the LBM/LSM coupling (paper Sec. II C, Fig. 1, Eqs. 12–16): which LBM nodes
/// are solid, fluid or vacuum given the interface LSM nodes, node creation and destruction as the
/// solid moves, the wall velocities of the boundary links (Eq. 13) and the spreading of the link
/// forces onto the LSM nodes (Eq. 16).
#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <new>
#include <vector>

#include "lbmlsm/fluid/fluid_lattice.hpp"

namespace lbmlsm::fluid {

/// What prepare_step() changed, and what the coming lattice step will do to the fluid's mass and
/// momentum, so that the caller can check the balances:
///
///   M(after step) − M(before prepare_step) = created.mass − destroyed.mass + bounce_back_mass
///   P(after step) − P(before prepare_step) = created.momentum − destroyed.momentum
///                                            − Σ_b F̄_b − rest_momentum
///
/// (M, P: FluidLattice::total_mass(), total_momentum(); Σ_b F̄_b: FluidLattice::
/// total_boundary_force() after the step). Both hold to round-off: collisions and free streaming
/// conserve mass and momentum exactly; a bounce-back at link (r, i) replaces the outgoing f_i* by
/// f_k = f_i* − 2 ρ_0 a_i e_i·v_b / c_f² (Eq. 12), which adds that (negative for e_i·v_b > 0)
/// mass and the momentum −(f_i* + f_k) e_i = −F_b (Eq. 14), and F_b = F̄_b + 2 ρ_0 a_i e_i
/// (Eq. 15).
struct CouplingStepReport {
  Index created = 0, destroyed = 0;  ///< fluid nodes created / destroyed this step
  MassMomentum created_total;        ///< mass and momentum entering the fluid with created nodes
  MassMomentum destroyed_total;      ///< mass and momentum leaving the fluid with destroyed nodes
  Index boundary_links = 0;          ///< links after the update
  bool neighbour_lists_rebuilt = false;  ///< the Verlet lists were rebuilt from scratch
  /// The Verlet lists were refreshed in part: `rebased_nodes` LSM nodes got new build positions
  /// and the links near them new lists (counted in new_links).
  bool neighbour_lists_refreshed = false;
  Index rebased_nodes = 0;

  // ---- additions -----------------------------------------------------------------------------
  Index solidified = 0;   ///< INACTIVE nodes that became SOLID (no fluid involved)
  Index inactivated = 0;  ///< freed SOLID nodes that touch no fluid and became INACTIVE
  Index new_links = 0;    ///< links that needed a new candidate list (0 when rebuilt)
  int creation_layers = 0;  ///< layers of the creation (2+ when freed nodes formed chains)
  bool geometry_changed = false;  ///< some node changed type (update_geometry() was called)
  /// Σ_b −2 ρ_0 a_i e_i·v_b / c_f² over the links: the mass that the bounce-back of the coming
  /// step adds to the fluid (Eq. 12).
  double bounce_back_mass = 0.0;
  /// Σ_b 2 ρ_0 a_i e_i over the links: the momentum removed from F_b by Eq. (15), i.e. what a
  /// fluid at rest at ρ_0 would give the walls in one step. For any closed fluid region it is
  /// zero (every interior pair r, r + e_i is counted once with e_i and once with −e_i), so it is
  /// round-off only; it is reported for the balance.
  Eigen::Vector3d rest_momentum = Eigen::Vector3d::Zero();
  /// Wall-clock seconds of the parts of prepare_step(): reading the input with the coverage
  /// test and the Verlet criterion (one pass); the coverage counts and node creation/destruction;
  /// update_geometry(); list maintenance (rebuild or new links); Eq. (13).
  double seconds_input = 0.0, seconds_classify = 0.0, seconds_geometry = 0.0,
         seconds_lists = 0.0, seconds_wall_velocity = 0.0;
};

/// Which implementation of the Eq. (13)/(16) passes a ShellCoupling uses (both give the same
/// results up to round-off: another grouping of the same sums).
enum class MappingPath {
  /// Blocks of 4 LSM nodes, 4-lane double vectors (the original path, kept as the plain
  /// reference the fast one is tested against).
  Reference,
  /// Blocks of 8 LSM nodes, 8-lane double vectors (one AVX-512 register, whose division costs
  /// what a 4-lane one does on this CPU), cache-line-aligned node blocks, one link at a time.
  Fast,
  /// The blocks of Fast, evaluated for up to 4 links of one boundary fluid node at a time over
  /// the union of their block lists: each block's positions (and velocities, Eq. 13) are loaded
  /// once for the group, and Eq. (16) reads and writes a block's node forces once per group.
  /// The same results as Fast bit for bit (the extra blocks of the union are beyond D for the
  /// links that did not list them and add exactly +0; see shell_coupling_node_groups.cpp).
  PerNode,
};

namespace detail {
/// Allocator of 64-byte-aligned storage (one 8-double vector block per cache line).
template <class T>
struct CacheLineAllocator {
  using value_type = T;
  CacheLineAllocator() = default;
  template <class U>
  CacheLineAllocator(const CacheLineAllocator<U>&) {}
  T* allocate(std::size_t n) {
    return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t{64}));
  }
  void deallocate(T* p, std::size_t) { ::operator delete(p, std::align_val_t{64}); }
  template <class U>
  bool operator==(const CacheLineAllocator<U>&) const { return true; }
  template <class U>
  bool operator!=(const CacheLineAllocator<U>&) const { return false; }
};
}  // namespace detail

/// Couples a FluidLattice to a set of interface LSM nodes (paper Sec. II C).
///
/// Classification (Fig. 1): an LBM node within √3/2 Δx (half the [111] lattice length) of any
/// interface LSM node is SOLID. Of the remaining nodes, the 18-connected region that contains
/// the interior point is FLUID; everything else is INACTIVE (vacuum). 18-connectivity is the
/// D3Q19 streaming connectivity: fluid streams along the twelve {110} links too, so two nodes
/// that share only an edge exchange fluid and belong to the same region; a 6-connected fill
/// would leave such nodes INACTIVE while the fluid beside them bounces back off them.
///
/// Per coupling step (Fig. 2): prepare_step(x, v) → lattice.step() → spread_forces(F).
///
/// The coupling owns the node types of the whole lattice: after initialize() the caller must
/// not change them (SOLID ⇔ within √3/2 of an LSM node is kept as an invariant). Uncovered
/// INACTIVE nodes are never turned into fluid, so a void that opened inside the material (freed
/// nodes with no fluid beside them) stays vacuum even if the fluid later reaches it; the fluid
/// then bounces back off it like off a wall, with the Eq. (13) velocity of that link.
///
/// Neighbour searches: the coverage test (√3/2) marks the ≤ 8 lattice nodes around each LSM node
/// directly, with a per-node coverage count updated only for LSM nodes whose marked set changed
/// (O(n) per step, no box pass). Eqs. (13) and (16) use one Verlet list per link, built with a
/// cell list of the LSM nodes (cell edge (D + skin)/2): the LSM nodes within D + skin/2 of the
/// link's midpoint at the build (r_b is fixed, so an LSM node within D of r_b now has moved less
/// than skin/2 since the build and was within D + skin/2). The LSM nodes are kept in a spatial
/// order internally, so a list is stored as the aligned vector blocks that hold a candidate
/// (MappingPath::Reference: 4 consecutive nodes along x; Fast and PerNode: one 2×2×2 brick of
/// the reference lattice in 8 slots) and evaluated with contiguous vector loads (the other nodes
/// of a block are beyond D and contribute +0). The lists are reused until some LSM node moved
/// more than skin/2 since its build position; then, if few nodes moved far, only the nodes that
/// moved more than skin/4 get new build positions and only the links within reach of them new
/// lists (build positions need not share one time: shell_coupling_refresh.cpp), else all lists
/// are rebuilt. When the link set changes, surviving links keep their lists and only new links
/// are searched. The weights 1/d² are computed from the current positions
/// every step.
///
/// Eq. (13) is a link-parallel pass. Eq. (16) is a scatter in ascending link order, parallel
/// over disjoint ranges of LSM nodes (each thread adds the contributions of every link to its
/// own nodes only), so no transposed list is needed and each node's force is summed in
/// ascending link (node, direction) order. MappingPath::PerNode runs both passes over groups of
/// up to 4 links of one fluid node and the union of their lists (same results as Fast).
///
/// Determinism: every sum runs over its terms in a canonical order: Eq. (13) in B = 4 or 8 lanes
/// by (slot mod B), each ascending, combined in a fixed order (slots depend only on the reference
/// positions); Eq. (16) per node in ascending link order. Terms beyond D contribute exactly +0.
/// Results are therefore bit-identical for any number of OpenMP threads and with or without
/// list reuse (hence after a restart). All paths use IEEE division and, in Fast and PerNode,
/// explicit fused multiply-adds only: the same bits on any x86-64 CPU.
///
/// Not thread-safe (one object is used by one thread; OpenMP is used inside).
class ShellCoupling {
 public:
  /// reference_positions: 3n packed undeformed positions of the interface LSM nodes (scene
  /// coordinates, the lattice's Grid::position() frame). cutoff: D of Eqs. (13) and (16).
  /// interior_point: a point inside the shell (seed of the fluid region). skin: Verlet skin.
  /// @throws lbmlsm::Error if the positions are not 3n finite values with n ≥ 1, if D ≤ 0 or
  ///         skin ≤ 0, or if n or the lattice size exceed 32-bit indices.
  ShellCoupling(FluidLattice& lattice, std::vector<double> reference_positions, double cutoff,
                const Eigen::Vector3d& interior_point, double skin = 1.0);

  /// Initial classification from `positions` (3n) as described above, then update_geometry()
  /// and the neighbour lists. Fluid nodes keep whatever distributions they have (nodes that
  /// become FLUID get f_eq(ρ_0, 0) from set_node_type(); the caller sets the initial state
  /// afterwards). Link wall velocities are zero until prepare_step().
  /// @throws lbmlsm::Error if the interior point lies outside the box or within √3/2 of an LSM
  ///         node (empty fluid region), or if the fluid region reaches a face of the box (the
  ///         shell does not enclose the interior point, or it is not inside the box).
  void initialize(const double* positions);

  /// Before each fluid step (Fig. 2), with the LSM positions and velocities (3n each):
  /// reclassifies; FLUID nodes now within √3/2 of an LSM node are destroyed (convert_to_solid());
  /// SOLID nodes no longer covered that touch (18 neighbours) a FLUID node are created with f_eq
  /// at the mean density of their fluid neighbours and the local wall velocity (Eq. 13 at the
  /// node) — in layers, each layer seeing the fluid of the previous ones, until nothing changes;
  /// freed nodes that touch no fluid become INACTIVE; uncovered INACTIVE nodes stay INACTIVE and
  /// covered ones become SOLID. Then update_geometry() if anything changed, and every link's
  /// wall_velocity by Eq. (13) at its midpoint.
  /// @throws lbmlsm::Error if initialize() was not called, a value is not finite, or some link
  ///         (or created node) has no LSM node within D (D too small for the lattice): the
  ///         lattice is left with that link's wall velocity zero.
  CouplingStepReport prepare_step(const double* positions, const double* velocities);

  /// After lattice.step(): the force on each interface LSM node, Eq. (16), from the links'
  /// F̄_b (Eq. 15), with the positions of the last prepare_step(). Writes 3n values. The force
  /// of each link is shared with weights (1/d²)/Σ(1/d²), so Σ over nodes = Σ over links to
  /// round-off.
  /// @throws lbmlsm::Error if prepare_step() was not called or the lattice geometry changed since.
  void spread_forces(double* forces) const;

  /// n, the number of interface LSM nodes.
  Index interface_node_count() const { return n_; }
  double cutoff() const { return cutoff_; }
  double skin() const { return skin_; }

  /// Links (indices into lattice.boundary_links()) that have no LSM node within D at the last
  /// prepare_step() or initialize(): their v_b and force cannot be mapped (prepare_step() refuses).
  const std::vector<Index>& unmapped_links() const { return unmapped_; }
  /// Eq. (13) at an arbitrary point with the current positions and velocities (a brute-force
  /// cell-list query): the inverse-square average of the velocities of the LSM nodes within D,
  /// summed in a fixed node order. `found` (optional) tells whether any node was within D;
  /// if none, returns zero.
  Eigen::Vector3d wall_velocity_at(const Eigen::Vector3d& point, bool* found = nullptr) const;
  /// Σ 1/d² over the LSM nodes within D of link `link`'s midpoint (the Eq. 13/16 normalisation),
  /// as of the last prepare_step().
  double link_weight_sum(Index link) const;

  /// The implementation of Eqs. (13) and (16) (default MappingPath::PerNode). Call before
  /// initialize(). @throws lbmlsm::Error if initialize() was already called.
  void set_mapping(MappingPath path);
  MappingPath mapping() const { return path_; }

  /// A partial refresh of the Verlet lists only while at most this share of the links would
  /// get new lists (default 0.3; 0 never refreshes, 1 whenever at most half the nodes are to be
  /// re-based): the work, never the results (for tests and measurements).
  void set_refresh_limit(double links_share) { refresh_limit_ = links_share; }
  /// Rebuild the Verlet lists from scratch at every prepare_step() (for tests and checks).
  void set_rebuild_every_step(bool on) { rebuild_every_step_ = on; }
  /// Number of Verlet-list rebuilds so far (initialize() counts one).
  std::int64_t list_rebuilds() const { return list_rebuilds_; }
  /// Number of partial refreshes so far: when some LSM node moved more than skin/2 since its
  /// build position but few did, only the nodes that moved more than skin/4 get new build
  /// positions and only the links within reach of them new lists (shell_coupling_refresh.cpp).
  std::int64_t list_refreshes() const { return list_refreshes_; }
  /// Total number of candidate (link, LSM node) pairs in the link lists (memory, cost).
  std::int64_t candidate_pairs() const;
  /// Number of (link, block of LSM nodes) entries the candidate lists are stored as: the
  /// vector evaluations per pass of Eq. (13) or (16).
  std::int64_t candidate_blocks() const;
  /// LSM nodes per block (vector lanes): 4 for MappingPath::Reference, 8 for Fast and PerNode.
  int block_lanes() const { return static_cast<int>(lanes_); }
  /// (link, block) weight evaluations of one Eq. (13) pass: candidate_blocks() for Reference
  /// and Fast; for PerNode Σ over groups of (links in the group) × (blocks in the union of
  /// their lists, or in their near lists if the last pass used those).
  std::int64_t evaluated_blocks() const;
  /// MappingPath::PerNode: how many Eq. (13) passes made the near lists (ran over the unions),
  /// and whether the last pass ran over the near lists.
  std::int64_t near_list_builds() const { return near_builds_; }
  bool near_lists_used() const { return near_used_; }
  /// (link, block) weight evaluations of the Eq. (16) pass after the last prepare_step():
  /// evaluated_blocks() for Reference and Fast; for PerNode only the blocks of each union with
  /// a node within D of one of the group's links.
  std::int64_t scattered_blocks() const;
  /// Number of link groups of MappingPath::PerNode (0 for the other paths).
  std::int64_t link_groups() const {
    return path_ == MappingPath::PerNode ? static_cast<std::int64_t>(group_count_.size()) : 0;
  }

 private:
  using I32 = std::int32_t;
  // MappingPath::PerNode: links per group (shell_coupling_node_groups.cpp).
  static constexpr std::int64_t kGroupLinks = 4;

  /// The positions and velocities into the blocked arrays of the link passes (pos4_, vel4_),
  /// in internal order; refuses non-finite velocities (positions: scan_positions()).
  void load(const double* positions, const double* velocities);
  bool covered(Index node) const { return cover_count_[static_cast<std::size_t>(node)] > 0; }
  /// One pass over the caller's positions (3n, caller order, contiguous): refuses non-finite
  /// values, returns the largest squared displacement since the last list build (built_), and
  /// collects in cover_changes_ the LSM nodes whose covered set (√3/2 test) changed.
  double scan_positions(const double* positions);
  /// Applies cover_changes_ to the coverage counts; appends lattice nodes whose count became or
  /// left zero to touched_.
  void apply_coverage_changes();
  /// Build positions = `positions` (built_ in caller order, bx_/by_/bz_ in internal order), then
  /// the cell list.
  void set_build_positions(const double* positions);
  /// Eq. (13) at a point over the cell list (current positions; build positions for the search).
  Eigen::Vector3d eq13_at(double x, double y, double z, bool* found) const;
  void build_cell_list();
  /// Candidate LSM nodes (internal indices) within `radius` of (x, y, z) at the build
  /// positions, ascending.
  void query_candidates(double x, double y, double z, double radius, std::vector<I32>& out) const;
  /// Block-level search (shell_coupling_bricks.cpp): the blocked build positions and the cell
  /// list of the blocks' centres, after build_cell_list(); use_bricks_ unless a block is wide.
  void build_brick_list();
  /// The blocks with a node within `radius` of (x, y, z) at the build positions, ascending, and
  /// their 24 build coordinates each with the lanes beyond at +inf, at the fronts of `blocks`
  /// and `pos` (which may be longer); returns their number (requires use_bricks_).
  using AlignedDoubles = std::vector<double, detail::CacheLineAllocator<double>>;
  std::size_t query_blocks(double x, double y, double z, double radius, std::vector<I32>& blocks,
                    AlignedDoubles& pos) const;
  /// Sorts distinct indices ascending (a bitmap over their range when it is dense).
  static void sort_candidates(std::vector<I32>& v);
  static void sort_candidates(I32* v, std::size_t n);
  /// Candidate lists of the links `which` (ascending indices), appended to blocks_.
  /// With `unions` (MappingPath::PerNode), also the unions of the groups build_groups() makes
  /// of the nodes whose links are all in `which`, in thread_unions_ (unions_made_).
  void append_lists(const std::vector<std::int64_t>& which, bool unions);
  /// Full rebuild of the link candidate lists (build positions = current).
  void rebuild_lists();
  /// Link set changed without a rebuild (links_changed: the lattice's link origins are this
  /// step's), or a partial refresh: carry the surviving links' lists over, give new links, and
  /// with `refresh` the links near a re-based LSM node, new lists. Returns their number.
  std::int64_t update_lists_for_new_links(bool links_changed = true, bool refresh = false);
  // Partial refresh of the Verlet lists (shell_coupling_refresh.cpp).
  /// The LSM nodes (caller's order) that moved more than skin/4 since the last build of their
  /// position, into moved_, and their reach into refresh_cells_; true if few enough nodes and
  /// links are concerned for a partial refresh (else the caller rebuilds all lists).
  bool select_moved_nodes(const double* positions);
  /// Build positions of moved_ = `positions` (the others kept), then the cell list.
  void rebase_moved_nodes(const double* positions);
  /// Marks the coarse cells near the new build position `positions` of a node of moved_.
  void mark_refreshed_region(const double* positions);
  /// Whether a link of fluid node `node` may have a re-based LSM node within D + skin/2.
  bool near_refreshed_region(Index node) const;
  /// link_node_ from the lattice's links (after a full rebuild of the lists).
  void set_link_nodes();
  /// Drops the lists of removed links from blocks_ (no change to any list).
  void compact_lists();
  /// Capacity for the appends until the next compaction of a list array with `live` entries.
  static void reserve_for_appends(std::vector<I32>& v, std::int64_t live);
  /// Block ranges of the Eq. (16) threads, balanced by (link, block) evaluations.
  void partition_nodes() const;
  void link_pass(CouplingStepReport& report);
  // The per-link sums of Eq. (13) (weight_sum_, wall velocities) and the node forces of
  // Eq. (16) into force4_, for each path (shell_coupling_mapping.cpp).
  void wall_velocities_reference();
  void wall_velocities_fast();
  void scatter_reference() const;
  void scatter_fast() const;
  // MappingPath::PerNode (shell_coupling_node_groups.cpp): the groups of links and the unions
  // of their lists (after every list change; reuses the unions of unchanged groups unless
  // `rebuilt`), and the two passes over them.
  void build_groups(bool rebuilt);
  void wall_velocities_per_node();
  double near_displacement2() const;
  void scatter_per_node() const;
  /// The blocks [lo, hi) whose node forces Eq. (16) thread t adds to (all blocks if !parallel).
  void thread_blocks_range(int t, bool parallel, I32& lo, I32& hi) const;

  FluidLattice& lattice_;
  Grid grid_;
  Index n_ = 0;
  std::vector<double> reference_;
  double cutoff_, cutoff2_, skin_;
  Eigen::Vector3d interior_;
  bool initialized_ = false;
  bool prepared_ = false;
  bool rebuild_every_step_ = false;
  std::int64_t list_rebuilds_ = 0;
  std::int64_t list_refreshes_ = 0;
  double refresh_limit_ = 0.3;
  // Partial refresh: the re-based LSM nodes (caller's order) and the coarse cells (edge
  // kRefreshCell lattice units, over the box) within reach of one of them, dilated.
  std::vector<I32> moved_;
  std::vector<std::uint8_t> refresh_cells_, refresh_scratch_;
  std::array<int, 3> refresh_dims_{0, 0, 0};
  MappingPath path_ = MappingPath::PerNode;
  std::size_t lanes_ = 8;  // LSM nodes per block of the link lists: 4 (Reference) or 8 (Fast)

  // LSM nodes are kept internally in a spatial order of the reference positions, so that the
  // nodes near a point share few vector blocks: MappingPath::Reference sorts by the rounded z,
  // y, then x (runs of consecutive indices along x, blocks of 4 consecutive nodes);
  // MappingPath::Fast by 2×2×2 bricks of the rounded positions, each brick one block of 8 slots
  // (lane = the node's corner of its brick; empty corners are +inf padding slots). order_[
  // internal] = the caller's index; slot_[internal] = the node's slot in pos4_ / vel4_ /
  // force4_ (ascending with the internal index); slots_ = number of slots, a multiple of 8.
  std::vector<I32> order_, slot_;
  // Per internal node: where its x sits in pos4_ / vel4_ / force4_, 3 B (slot / B) + slot mod B.
  std::vector<std::uint32_t> blocked_;
  Index slots_ = 0;
  /// Computes order_, slot_, slots_ for path_ and sizes pos4_, vel4_, force4_.
  void arrange_nodes();
  // Build positions of the Verlet lists, in internal order (structure of arrays, padded to a
  // multiple of 8 with nodes at +inf) for the cell list, and in the caller's order (3n) for the
  // displacement test.
  std::vector<double> bx_, by_, bz_, built_;
  // The same current positions and velocities blocked by lanes_ (B) for the link passes
  // (Eqs. 13, 16): block k holds x, y, z (then vx, vy, vz) of nodes Bk..Bk+B-1, so one
  // candidate block is 3B contiguous doubles (for B = 8 three aligned cache lines) instead of
  // six scattered pieces.
  AlignedDoubles pos4_, vel4_;

  // Coverage (√3/2 test): per LSM node (caller's order) a key of its covered lattice nodes:
  // 0 if none, else (c << 8) | mask, where c is the linear index of the lower corner of its unit
  // cell in the box grown by one node on each side and bit k of the mask says whether corner k
  // (x + (k & 1), y + (k >> 1 & 1), z + (k >> 2)) is within √3/2. Per lattice node, the number
  // of LSM nodes covering it.
  std::vector<std::uint64_t> cover_key_;
  struct CoverChange {  // an LSM node whose covered set changed in scan_positions()
    I32 node;           // caller's index
    std::uint64_t key;  // its new key
  };
  std::vector<std::vector<CoverChange>> cover_changes_;  // per thread
  std::vector<std::uint16_t> cover_count_;
  std::vector<Index> touched_;
  std::vector<std::uint8_t> node_marks_;  // scratch of sort_unique_nodes(): all zero
  std::vector<Index> freed_, layer_;
  std::vector<double> layer_density_;
  std::vector<Eigen::Vector3d> layer_velocity_;
  std::vector<std::uint8_t> layer_found_;  // per layer node: some LSM node within D (Eq. 13)

  // Cell list of the LSM nodes at the build positions.
  double cell_size_ = 0.0;
  Eigen::Vector3d cell_origin_ = Eigen::Vector3d::Zero();
  std::array<int, 3> cell_dims_{1, 1, 1};
  std::vector<I32> cell_start_, cell_nodes_;
  std::vector<double> cell_x_, cell_y_, cell_z_;  // build positions of cell_nodes_, same order
  // The blocks at the build positions: 24 coordinates per block (lanes_ of them used, padding
  // +inf), and the cells (those of the node cell list) of their centres, ascending block index
  // within a cell; brick_radius_ = the largest distance of a node from its block's centre.
  AlignedDoubles brick_pos_;
  std::vector<I32> brick_cell_start_, brick_cell_ids_;
  std::vector<double> brick_cx_, brick_cy_, brick_cz_;
  std::array<std::vector<double>, 3> brick_centre_;  // scratch of build_brick_list(), by block
  double brick_radius_ = 0.0;
  bool use_bricks_ = false;

  // Link candidate lists: per current link, the aligned blocks of B internal LSM indices that
  // hold a node within D + skin/2 of its midpoint at the build, ascending, in blocks_.
  std::vector<std::int64_t> block_offset_;  // per current link, into blocks_
  std::vector<I32> block_count_;            // per current link
  std::vector<I32> candidate_count_;        // per current link: candidates (statistics)
  // Per current link, its fluid node (BoundaryLink::node, carried over by the link origins):
  // what build_groups() reads to split the links into groups.
  std::vector<I32> link_node_, old_link_node_;
  // Per current link, the old link whose list it kept, or −1 (new link, or refreshed list).
  std::vector<Index> list_origin_;
  std::vector<I32> blocks_;
  std::vector<I32> blocks_spare_;  // blocks_ before the last compaction (its pages are kept)
  std::int64_t live_blocks_ = 0;
  std::vector<std::int64_t> old_block_offset_;
  std::vector<I32> old_block_count_, old_candidate_count_;
  // MappingPath::PerNode: group g = links [group_first_[g], group_first_[g + 1]) of one fluid
  // node (≤ 4, consecutive); the ascending union of their block lists in group_blocks_.
  std::vector<std::int64_t> group_first_;   // per group + 1, into the current links
  std::vector<std::int64_t> group_offset_;  // per group, into group_blocks_
  std::vector<I32> group_count_;            // per group
  std::vector<I32> group_blocks_;
  std::vector<I32> group_blocks_spare_;  // group_blocks_ before the last compaction
  // Per group, at group_offset_[g] in group_live_ (sized as group_blocks_): the blocks of its
  // union that held a node within D of one of its links in the last Eq. (13) pass, ascending,
  // group_live_count_[g] of them; Eq. (16) of the same step visits only these.
  std::vector<I32> group_live_;
  std::vector<I32> group_live_count_;
  // Per group, at group_offset_[g] in group_near_: the blocks of its union with a node within
  // D + 0.1 of one of its links at near_pos4_ (pos4_ of the pass that made them), ascending;
  // Eq. (13) runs over them while no node moved more than 0.09 since (node_groups.cpp).
  std::vector<I32> group_near_;
  std::vector<I32> group_near_count_;  // per group; −1: not made yet
  std::vector<I32> old_group_near_count_;
  AlignedDoubles near_pos4_;
  bool near_valid_ = false, near_used_ = false;
  std::int64_t near_builds_ = 0;
  std::int64_t live_group_blocks_ = 0;
  std::vector<std::int64_t> old_group_first_, old_group_offset_;
  std::vector<I32> old_group_count_;
  std::vector<double> weight_sum_;  // Σ 1/d² per current link
  std::vector<Index> unmapped_;
  Index prepared_links_ = -1;

  // Eq. (16): per link F̄_b / Σ 1/d², node accumulators, thread ranges of blocks.
  mutable std::vector<double> gx_, gy_, gz_, fx_, fy_, fz_;
  mutable AlignedDoubles force4_;  // node accumulators, blocked like pos4_
  mutable std::vector<std::int64_t> node_split_;

  // Scratch.
  std::vector<std::vector<I32>> thread_blocks_;
  // append_lists(): each thread's lists (sizes are high-water marks) and their entries.
  std::vector<std::vector<I32>> thread_lists_;
  std::vector<std::size_t> thread_used_;
  // append_lists() with unions: per thread, its groups' unions (the first `used` entries of
  // `blocks`, a high-water array), their sizes and first links, groups in order.
  struct ThreadUnions {
    std::vector<I32> blocks, counts;
    std::vector<std::int64_t> firsts;
    std::size_t used = 0;
  };
  std::vector<ThreadUnions> thread_unions_;
  bool unions_made_ = false;
  // build_groups(): those unions by first link (ascending), and where each is.
  struct PreUnion {
    I32 thread, count;
    std::size_t offset;
  };
  std::vector<std::int64_t> pre_first_;
  std::vector<PreUnion> pre_at_;
  std::vector<std::int64_t> which_, group_begin_;
};

}  // namespace lbmlsm::fluid
