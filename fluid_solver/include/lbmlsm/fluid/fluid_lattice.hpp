#pragma once
/// @file fluid_lattice.hpp
/// The state and the interface shared by the two D3Q19 kernels (ReferenceFluidLattice,
/// FastFluidLattice): node types, the boundary-link list, node creation and destruction
/// (paper Sec. II A, II C, Eqs. 1–7, 12–15).
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <vector>

#include "lbmlsm/fluid/boundary_link.hpp"
#include "lbmlsm/fluid/d3q19.hpp"
#include "lbmlsm/fluid/fluid_moments.hpp"
#include "lbmlsm/fluid/grid.hpp"
#include "lbmlsm/fluid/node_type.hpp"
#include "lbmlsm/fluid/relaxation.hpp"

namespace lbmlsm::fluid {

/// Mass and momentum carried by one node (returned by the node conversions so that the caller
/// can account for what enters or leaves the fluid).
struct MassMomentum {
  double mass = 0.0;
  Eigen::Vector3d momentum = Eigen::Vector3d::Zero();
};

/// A D3Q19 lattice Boltzmann fluid on a periodic Grid, with Ladd's collision (Eqs. 5–6) and
/// moving-wall link bounce-back (Eq. 12) with momentum-exchange forces (Eqs. 14–15).
///
/// Time stepping follows Eq. (1): the state at time t is the pre-collision distribution
/// f_i(r, t) on every FLUID node; step() collides, streams to fluid neighbours and bounces back
/// at every BoundaryLink, giving f_i(r, t+1), and leaves the link forces F̄_b(t + 1/2).
///
/// Usage:
///   1. construct (every node FLUID at rest at ρ_0), set_node_type() for walls / vacuum,
///      set_equilibrium() or set_distributions() for the initial state;
///   2. update_geometry() — builds boundary_links() (and the kernel's own lists);
///   3. per step: write BoundaryLink::wall_velocity (or set_wall_velocities()), step(), read
///      BoundaryLink::force;
///   4. when the solid moves: convert_to_fluid() / convert_to_solid(), then update_geometry()
///      again (which rebuilds the list: wall velocities must be written anew).
///
/// The bounce-back term uses the reference density ρ_0, not the local one:
/// f_k(r, t+1) = f_i*(r, t) − 2 ρ_0 a_i e_i·v_b / c_f² (Eq. 12 in Ladd's standard form; the
/// local-density variant differs at O(δρ·v_b)). Eq. (15) subtracts 2 ρ_0 a_i e_i (a vector along
/// e_i: the momentum exchanged by fluid at rest at ρ_0), so a fluid at rest at ρ_0 exerts no force.
///
/// Not thread-safe; the kernels use OpenMP inside step().
class FluidLattice {
 public:
  /// All nodes start FLUID with f = f_eq(ρ_0, 0).
  /// @throws lbmlsm::Error if reference_density ≤ 0 or the relaxation eigenvalues lie outside
  ///         (−2, 0).
  FluidLattice(const Grid& grid, double reference_density, const RelaxationParameters& relaxation);
  virtual ~FluidLattice();
  FluidLattice(const FluidLattice&) = delete;
  FluidLattice& operator=(const FluidLattice&) = delete;

  /// Name of the kernel, for reports ("reference", "fast").
  virtual const char* kernel_name() const = 0;

  const Grid& grid() const { return grid_; }
  /// ρ_0, the scene's fluid density: used in Eq. (12) and subtracted in Eq. (15).
  double reference_density() const { return reference_density_; }
  const RelaxationParameters& relaxation() const { return relaxation_; }
  /// Number of completed steps.
  std::int64_t time() const { return time_; }
  /// Restart from a checkpoint: sets the number of completed steps (the fast kernel's AA
  /// layout alternates with it). Call it before set_distributions() of the restored state:
  /// distributions set before it are not preserved.
  void restore_time(std::int64_t time);

  // ---- node states ---------------------------------------------------------------------------
  NodeType node_type(Index node) const { return node_types_[static_cast<std::size_t>(node)]; }
  const std::vector<NodeType>& node_types() const { return node_types_; }
  /// Number of FLUID nodes.
  Index fluid_node_count() const { return fluid_count_; }
  /// Scene set-up: a node that becomes FLUID gets f_eq(ρ_0, 0); a FLUID node that becomes
  /// SOLID or INACTIVE loses its fluid (use convert_to_solid() to account for it).
  /// Invalidates the geometry until update_geometry().
  void set_node_type(Index node, NodeType type);
  /// Node creation (Sec. II C): a non-fluid node becomes FLUID with f = f_eq(density, velocity)
  /// (Eq. 3). The paper takes the density as the mean of the neighbouring fluid nodes
  /// (mean_neighbour_density()) and the velocity as the local wall velocity. Returns the mass and
  /// momentum created. Invalidates the geometry until update_geometry().
  /// @throws lbmlsm::Error if the node is already FLUID or density ≤ 0.
  MassMomentum convert_to_fluid(Index node, double density, const Eigen::Vector3d& velocity);
  /// Node destruction (Sec. II C): a FLUID node becomes SOLID; returns the mass and momentum
  /// that left the fluid with it. Invalidates the geometry until update_geometry().
  /// @throws lbmlsm::Error if the node is not FLUID.
  MassMomentum convert_to_solid(Index node);
  /// Mean density of the FLUID nodes among the 18 neighbours of `node`, or ρ_0 if there are none.
  double mean_neighbour_density(Index node) const;

  /// How update_geometry() rebuilds the link list and the kernel's node lists.
  ///  - Automatic: only around the nodes whose type changed since the last update (cost
  ///    O(changed nodes + links + kernel segments), independent of the box volume), or a full
  ///    rebuild when that is cheaper or nothing was built yet;
  ///  - Full: a pass over the whole box.
  /// Both give the same boundary_links() and the same kernel lists.
  enum class GeometryUpdate { Automatic, Full };
  /// Rebuilds boundary_links() and the kernel's node lists after node types changed. All link
  /// wall velocities are reset to zero and forces to zero. If no node became or stopped being
  /// FLUID (only SOLID <-> INACTIVE), Automatic keeps the list and the kernel's lists as they
  /// are (they are what a rebuild would make) and link_origins() is the identity.
  void update_geometry(GeometryUpdate mode = GeometryUpdate::Automatic);
  /// After update_geometry(): for each link of boundary_links(), the index of the link with the
  /// same (node, direction) in the list before that update, or −1 if the link is new. Lets a
  /// caller carry per-link data (e.g. neighbour lists) across geometry changes.
  const std::vector<Index>& link_origins() const { return link_origins_; }
  /// True if the last update_geometry() was incremental (diagnostics, tests).
  bool last_geometry_update_incremental() const { return last_update_incremental_; }
  /// False between a node-type change and the next update_geometry().
  bool geometry_up_to_date() const { return geometry_up_to_date_; }

  // ---- boundary links ------------------------------------------------------------------------
  /// Every (fluid node, direction) pair whose neighbour is SOLID or INACTIVE, ordered by node
  /// index then direction. Write wall_velocity, read force.
  /// @throws lbmlsm::Error if the geometry is not up to date.
  std::vector<BoundaryLink>& boundary_links();
  const std::vector<BoundaryLink>& boundary_links() const;
  /// Counts the update_geometry() calls: while it stays the same, boundary_links() keeps its
  /// links (node, direction, wall node, midpoint); only wall velocities and forces change.
  std::uint64_t geometry_version() const { return geometry_version_; }
  /// Sets every link's wall_velocity to velocity(midpoint), for prescribed motions.
  void set_wall_velocities(const std::function<Eigen::Vector3d(const Eigen::Vector3d&)>& velocity);
  /// Σ over links of F̄_b (Eq. 15) of the last step.
  Eigen::Vector3d total_boundary_force() const;

  // ---- distributions and moments ---------------------------------------------------------------
  /// The pre-collision f_0..f_18 of a FLUID node at the current time.
  virtual void get_distributions(Index node, double* f) const = 0;
  /// Overwrites the pre-collision f_0..f_18 of a FLUID node.
  virtual void set_distributions(Index node, const double* f) = 0;
  /// Sets a FLUID node to f_eq(density, velocity) (Eq. 3).
  void set_equilibrium(Index node, double density, const Eigen::Vector3d& velocity);
  /// ρ of Eq. (2) at a FLUID node.
  double density(Index node) const;
  /// j = ρ v of Eq. (2) at a FLUID node.
  Eigen::Vector3d momentum(Index node) const;
  /// v = j / ρ at a FLUID node.
  Eigen::Vector3d velocity(Index node) const;
  /// Σ ρ over FLUID nodes.
  double total_mass() const;
  /// Σ j over FLUID nodes.
  Eigen::Vector3d total_momentum() const;
  /// Mass, momentum, kinetic energy and the guards' extremes over the FLUID nodes in one pass
  /// (the summation order FluidMoments documents: bit-identical for any thread count and equal
  /// to reference_fluid_moments()). The default is reference_fluid_moments(); kernels override it.
  virtual FluidMoments fluid_moments() const;
  /// The plain pass (the oracle of the kernels' fluid_moments()): every node of the box in index
  /// order, get_distributions() on each FLUID node. Serial.
  FluidMoments reference_fluid_moments() const;

  /// Advances one time step (Eq. 1 with Eq. 12 at the links), then time() += 1.
  /// @throws lbmlsm::Error if the geometry is not up to date.
  void step();
  /// step(), then fluid_moments() of the new state, bit for bit. A kernel may compute the
  /// moments during its step, from data still in its caches (FastFluidLattice does); the
  /// default runs the separate pass.
  /// @throws lbmlsm::Error if the geometry is not up to date.
  FluidMoments step_with_moments();

 protected:
  /// The kernel's step: collide, stream, bounce back with links_[·].wall_velocity, write
  /// links_[·].force.
  virtual void do_step() = 0;
  /// do_step() that also computes fluid_moments() of the state it leaves into `moments` and
  /// returns true; or returns false after do_step() alone (the default), and step_with_moments()
  /// then runs fluid_moments().
  virtual bool do_step_with_moments(FluidMoments& moments);
  /// Called by update_geometry() after links_ was rebuilt over the whole box.
  virtual void on_geometry_changed() = 0;
  /// Called by an incremental update_geometry() instead of on_geometry_changed(), with the
  /// sorted, unique nodes whose type changed since the previous update. The default does the
  /// full on_geometry_changed(). Not called when no node became or stopped being FLUID: a
  /// kernel's lists may depend on which nodes are FLUID, not on SOLID against INACTIVE.
  virtual void on_geometry_changed_incremental(const std::vector<Index>& changed_nodes);

  /// Called by restore_time() after time() changed; a kernel whose layout depends on the step
  /// parity adopts the layout of the new time. The default does nothing.
  virtual void on_time_restored() {}

  /// Throws unless the node exists and is FLUID.
  void check_fluid(Index node, const char* what) const;

  Grid grid_;
  double reference_density_;
  RelaxationParameters relaxation_;
  std::vector<NodeType> node_types_;
  std::vector<BoundaryLink> links_;

 private:
  /// Records a node-type change for the next incremental update_geometry().
  void note_type_change(Index node);
  /// The 18 periodic neighbours of node (x, y, z) (D3Q19 directions 1..18) into out[1..18].
  void neighbours(int x, int y, int z, Index* out) const;
  void rebuild_links_full();
  void rebuild_links_incremental();

  Index fluid_count_;
  std::int64_t time_ = 0;
  bool geometry_up_to_date_ = false;
  std::vector<Index> pending_changes_;  ///< nodes whose type changed since the last update
  bool pending_overflow_ = true;        ///< too many changes (or never built): full rebuild
  bool last_update_incremental_ = false;
  bool fluid_set_changed_ = false;      ///< a node became or stopped being FLUID since the update
  std::uint64_t geometry_version_ = 0;
  std::vector<BoundaryLink> scratch_links_;  ///< the previous list during an update
  std::vector<Index> link_origins_;
  std::vector<Index> affected_;  ///< scratch: changed nodes and their neighbours
  /// Scratch of rebuild_links_incremental(): per thread, the links and origins of its affected
  /// nodes and its runs of the merged list (`part` ≥ 0: from that thread's fresh links, −1: old
  /// links), and all runs with their output positions.
  struct LinkRun {
    std::size_t out, from, count;
    int part;
  };
  struct FreshLinks {
    std::vector<BoundaryLink> links;
    std::vector<Index> origins;
  };
  std::vector<FreshLinks> fresh_parts_;
  std::vector<std::vector<LinkRun>> run_parts_;
  std::vector<LinkRun> link_runs_;
  std::vector<std::uint8_t> node_marks_;  ///< scratch of sort_unique_nodes(): all zero
};

}  // namespace lbmlsm::fluid
