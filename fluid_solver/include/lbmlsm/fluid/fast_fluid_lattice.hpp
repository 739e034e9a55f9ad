#pragma once
/// @file fast_fluid_lattice.hpp
/// The production D3Q19 kernel: structure of arrays, fused stream–collide with the in-place
/// AA pattern, OpenMP.
#include <array>
#include <cstddef>
#include <memory>
#include <vector>

#include "lbmlsm/fluid/fluid_lattice.hpp"

namespace lbmlsm::fluid {

/// Fast kernel. Same physics as ReferenceFluidLattice (Eqs. 1–7, 12–15) to round-off.
///
/// Memory: one distribution array f[i][node] (structure of arrays, float64, one row of the
/// box per i, rows padded so that the 19 streams do not alias in the caches), allocated and
/// first touched by the threads that later update it. No second array, no allocation per step.
///
/// AA pattern (Bailey et al. 2009): steps alternate between two layouts, so that every step
/// reads and writes the same 19 slots per node and no write-allocate traffic arises.
///  - "natural" layout (after an even number of steps): f_i(r) is in slot i of node r.
///    An even step reads the 19 local slots, collides (Eq. 6) and writes f_i*(r) into slot
///    opposite(i) of node r — no streaming yet.
///  - "swapped" layout (after an odd number of steps): f_i(r) is in slot opposite(i) of node
///    r − e_i. An odd step gathers these from the neighbours, collides and scatters f_i*(r) to
///    slot i of node r + e_i, which is the natural layout again.
/// Bounce-back (Eq. 12) uses the slots of the wall node r + e_i as a buffer: after an even step
/// a link pass writes f_i*(r) − 2ρ_0 a_i e_i·v_b/c_f² into slot i of the wall node, where the odd
/// step gathers it from; after an odd step a link pass moves the value the odd step scattered
/// there back into slot opposite(i) of r, with the same correction. Each (wall node, i) slot
/// belongs to exactly one link, so both passes are free of conflicts. The link passes also
/// compute F̄_b (Eqs. 14, 15). Node conversions work in either layout (get/set_distributions
/// address the right slots).
///
/// Only fluid nodes cost work: update_geometry() builds maximal x-runs of FLUID nodes, split at
/// the periodic x faces into segments of constant neighbour offsets, and balances them over the
/// OpenMP threads (static partition by node count plus mean links per segment). An incremental update
/// rebuilds only the x-rows that contain a changed node. The inner loop is branch-free,
/// vectorised (`omp simd`), works in place on one set of 19 pointers (f_i* goes where
/// f_opposite(i) was read, in both layouts), and software-prefetches the 19 streams ahead into L2
/// along the thread's sequence of fluid nodes (not the box index, which would fetch the non-fluid
/// nodes beyond the end of short runs), together with the slot each of those nodes' links writes.
/// Each segment's links are bounced back right after its collision, in the same parallel region
/// (one fork/join per step).
class FastFluidLattice final : public FluidLattice {
 public:
  FastFluidLattice(const Grid& grid, double reference_density,
                   const RelaxationParameters& relaxation);
  ~FastFluidLattice() override;

  const char* kernel_name() const override { return "fast"; }
  void get_distributions(Index node, double* f) const override;
  void set_distributions(Index node, const double* f) override;
  /// One pass over the fluid segments in either AA layout (fast_fluid_moments.cpp), OpenMP
  /// over the fixed blocks of FluidMoments: equal to reference_fluid_moments() bit for bit.
  FluidMoments fluid_moments() const override;

  /// Lattices with at most this many fluid nodes step on one thread: small lattices would
  /// otherwise spend their time in OpenMP barriers (and stall on a shared, busy machine).
  static constexpr Index parallel_threshold = 32768;

  /// True after an odd number of steps (the AA "swapped" layout); for tests and diagnostics.
  bool swapped_layout() const { return swapped_; }
  /// Blocks of FluidMoments that the last step_with_moments() summed inside the threads' sweeps
  /// (the rest after its barrier); for tests and diagnostics.
  Index moments_blocks_in_sweep() const { return moments_blocks_in_sweep_; }

 protected:
  void do_step() override;
  /// The step with fluid_moments() of the state it leaves, fused (bit for bit the separate
  /// pass): each thread sums a block of FluidMoments as soon as its sweep has finished every row
  /// the block's moments read (the block's rows and their y/z neighbour rows), from data still in
  /// L2/L3 about two planes behind the collision; the blocks that read another thread's rows
  /// (at the partition's seams) or wrap around the z faces follow after a barrier.
  bool do_step_with_moments(FluidMoments& moments) override;
  void on_geometry_changed() override;
  void on_geometry_changed_incremental(const std::vector<Index>& changed_nodes) override;
  /// The AA layout after an even number of steps is the plain one, after an odd number the
  /// swapped one (do_step() alternates them from time 0).
  void on_time_restored() override { swapped_ = (time() % 2) != 0; }

 private:
  /// Consecutive FLUID nodes [begin, end) of one x-row, all with the same periodic neighbour
  /// offsets: offset[i] = index(r + e_i) − index(r).
  struct Segment {
    Index begin;
    Index end;
    std::array<Index, D3Q19::Q> offset;
  };

  /// Address of slot i of `node` in the single distribution array.
  double& slot(int i, Index node) { return data_[static_cast<std::size_t>(i) * stride_ + node]; }
  double slot(int i, Index node) const {
    return data_[static_cast<std::size_t>(i) * stride_ + node];
  }
  /// Where f_i(node) lives in the current layout.
  std::size_t slot_of(Index node, int i) const;

  /// One step's work on segments [first, last): collision (and, odd steps, streaming) of
  /// their nodes, each segment followed at once by the bounce-back of its links (while its
  /// slots are still in cache).
  /// What a thread's sweep may sum of the fused moments (do_step_with_moments()): blocks
  /// [next, end) in order, each one only if every row it reads lies in (low_row, high_row), the
  /// rows that hold no other thread's segment.
  struct MomentsCursor {
    Index next, end;
    Index low_row, high_row;
    bool swapped;  ///< the layout the step leaves
  };
  void step_segments(std::size_t first, std::size_t last, bool odd,
                     MomentsCursor* moments = nullptr);
  /// The sweep, with the fused moments into `moments` if not null.
  void sweep(FluidMoments* moments);
  /// Sums the cursor's blocks whose rows all lie below `done_row` (finished by this thread).
  void moments_up_to(MomentsCursor& cursor, Index done_row);
  /// FluidMoments of block b (lattice nodes [b·kBlock, (b+1)·kBlock)) in the given layout: one
  /// block of fluid_moments() (fast_fluid_moments.cpp).
  FluidMoments block_moments(Index b, bool swapped) const;
  /// The link pass of one segment's links after an even / odd collision (Eqs. 12, 14, 15).
  void links_after_even(std::size_t link_begin, std::size_t link_end);
  void links_after_odd(std::size_t link_begin, std::size_t link_end);
  void partition_threads(int threads);
  /// Appends the segments of x-row (y, z) to out.
  void add_row_segments(int y, int z, std::vector<Segment>& out) const;

  std::size_t stride_ = 0;  ///< distance between the rows of f[i] (≥ number of nodes)
  struct FreeDeleter {
    void operator()(double* p) const;
  };
  std::unique_ptr<double[], FreeDeleter> data_;
  bool swapped_ = false;
  std::vector<Segment> segments_;
  std::vector<Segment> scratch_segments_;  ///< the previous list during an incremental update
  std::vector<Index> changed_rows_;        ///< scratch of the incremental update
  std::vector<std::size_t>
      thread_begin_;  ///< thread t owns segments [thread_begin_[t], thread_begin_[t+1])
  int partition_threads_ = 0;
  /// Per block of FluidMoments: the lowest and highest x-row (y + ny·z) its moments read, the
  /// block's rows and their y/z neighbours with periodic wrap; {−1, rows} for a block whose
  /// neighbour rows wrap around the z faces (summed after the barrier). Fixed by the grid.
  std::vector<std::array<Index, 2>> block_rows_;
  std::vector<FluidMoments> block_partial_;  ///< the fused moments' block sums
  std::vector<unsigned char> block_done_;     ///< whether a thread's sweep summed the block
  Index moments_blocks_in_sweep_ = 0;
  std::array<double, D3Q19::Q> rest_;  ///< ρ_0 a_i, for the force subtraction of Eq. (15)
  /// What the link passes need of a link's direction i, in one 64-byte record: e_i, 2ρ_0 a_i/c_f²
  /// (Eq. 12), ρ_0 a_i/c_f², 2ρ_0 a_i (Eq. 15), and the offsets of the rows of slot i and slot
  /// opposite(i) in the distribution array.
  struct alignas(64) LinkDirection {
    double e[3];
    double bounce, half_bounce, twice_rest;
    std::size_t row, row_opposite;
  };
  std::array<LinkDirection, D3Q19::Q> link_directions_;
};

}  // namespace lbmlsm::fluid
