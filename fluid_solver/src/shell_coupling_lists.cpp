// ShellCoupling's neighbour searches (paper Sec. II C, Eqs. 13 and 16): the cell list of the
// interface LSM nodes at the build positions, point queries (Eq. 13 at created fluid nodes), and
// the Verlet lists of the boundary links: full rebuilds, lists for new links, compaction. The
// candidates come by blocks where the blocks are compact (shell_coupling_bricks.cpp), else node
// by node from the cell list here; both give the same candidates.
//
// Compiled with -ffp-contract=off (fluid_solver/CMakeLists.txt), as shell_coupling.cpp: the
// squared distances of the list filters are the expressions of the scalar code, bit for bit.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"
#include "cell_rows.hpp"
#include "mapping_vectors.hpp"

namespace lbmlsm::fluid {

namespace {

using namespace mapping;

// Largest |e_i / 2| of D3Q19: a link midpoint lies within this distance of its fluid node.
constexpr double kHalfDiagonal = 0.70710678118654757;
constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace

// ---- cell list and point queries -------------------------------------------------------------

void ShellCoupling::build_cell_list() {
  const auto n = static_cast<std::size_t>(n_);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(kInf), hi = Eigen::Vector3d::Constant(-kInf);
  for (std::size_t j = 0; j < n; ++j) {
    const Eigen::Vector3d b(bx_[j], by_[j], bz_[j]);
    lo = lo.cwiseMin(b);
    hi = hi.cwiseMax(b);
  }
  // Cell edge (D + skin) / 2: a query of radius D + skin/2 (+ √2/2) spans 4–6 cells per axis,
  // and only the cells of each row (x) that meet the ball are read, as one run (below). With
  // edge D + skin, 3–4 cells per axis, a query read ≈ 6× the nodes in its ball; now ≈ 2×.
  // Larger cells if the LSM nodes are spread so far apart that the cells would outnumber them.
  cell_size_ = 0.5 * (cutoff_ + skin_);
  const double max_cells = 8.0 * static_cast<double>(n) + 64.0;
  while (true) {
    double cells = 1.0;
    for (int a = 0; a < 3; ++a) cells *= std::floor((hi[a] - lo[a]) / cell_size_) + 1.0;
    if (cells <= max_cells) break;
    cell_size_ *= 1.5;
  }
  cell_origin_ = lo;
  for (int a = 0; a < 3; ++a)
    cell_dims_[static_cast<std::size_t>(a)] =
        static_cast<int>(std::floor((hi[a] - lo[a]) / cell_size_)) + 1;
  const std::size_t cells = static_cast<std::size_t>(cell_dims_[0]) *
                            static_cast<std::size_t>(cell_dims_[1]) *
                            static_cast<std::size_t>(cell_dims_[2]);
  const auto cell_of = [&](std::size_t j) {
    const double b[3] = {bx_[j], by_[j], bz_[j]};
    std::size_t index = 0;
    for (int a = 2; a >= 0; --a) {
      const int d = cell_dims_[static_cast<std::size_t>(a)];
      const int c = std::clamp(static_cast<int>((b[a] - cell_origin_[a]) / cell_size_), 0, d - 1);
      index = index * static_cast<std::size_t>(d) + static_cast<std::size_t>(c);
    }
    return index;
  };
  cell_start_.assign(cells + 1, 0);
  for (std::size_t j = 0; j < n; ++j) ++cell_start_[cell_of(j) + 1];
  for (std::size_t c = 0; c < cells; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_nodes_.resize(n);
  std::vector<I32> cursor(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t j = 0; j < n; ++j) {
    cell_nodes_[static_cast<std::size_t>(cursor[cell_of(j)]++)] = static_cast<I32>(j);
  }
  // The build positions in cell order too: a run of cells is one contiguous vector loop.
  cell_x_.resize(n), cell_y_.resize(n), cell_z_.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const auto j = static_cast<std::size_t>(cell_nodes_[k]);
    cell_x_[k] = bx_[j], cell_y_[k] = by_[j], cell_z_[k] = bz_[j];
  }
}

void ShellCoupling::query_candidates(double x, double y, double z, double radius,
                                     std::vector<I32>& out) const {
  // The nodes with d² ≤ radius² at the build positions, ascending. Cells are read only where
  // they meet the ball grown by kCellMargin, which is far above the rounding of the cell bounds
  // (coordinates ~100, ulp ~1e-14): every node that passes the test lies in a cell read, so the
  // set is that of a test of every node, whatever the cell size.
  constexpr double kCellMargin = 1e-6;
  out.clear();
  const double p[3] = {x, y, z};
  const double r2 = radius * radius;
  for_each_cell_run_in_ball(p, radius + kCellMargin, cell_origin_, cell_size_, cell_dims_,
                            [&](std::size_t first, std::size_t end) {
    const auto k0 = static_cast<std::size_t>(cell_start_[first]);
    const auto k1 = static_cast<std::size_t>(cell_start_[end]);
    std::size_t w_out = out.size();
    out.resize(w_out + (k1 - k0));
    I32* o = out.data();
    for (std::size_t k = k0; k < k1; ++k) {
      const double dx = cell_x_[k] - x, dy = cell_y_[k] - y, dz = cell_z_[k] - z;
      o[w_out] = cell_nodes_[k];  // kept only if within (no branch)
      w_out += dx * dx + dy * dy + dz * dz <= r2 ? 1 : 0;
    }
    out.resize(w_out);
  });
  sort_candidates(out);
}

void ShellCoupling::sort_candidates(std::vector<I32>& v) {
  sort_candidates(v.data(), v.size());
}

void ShellCoupling::sort_candidates(I32* v, std::size_t n) {
  // The candidates of one ball are distinct indices in a range a few times their number (the
  // internal order is spatial): a bitmap of that range gives the ascending order in O(range/64 +
  // count), where a comparison sort of ~800 indices took most of a list build.
  if (n < 32) {
    std::sort(v, v + n);
    return;
  }
  const auto [lo_it, hi_it] = std::minmax_element(v, v + n);
  const I32 lo = *lo_it;
  const auto range = static_cast<std::size_t>(*hi_it - lo) + 1;
  if (range > 64 * n) {
    std::sort(v, v + n);
    return;
  }
  thread_local std::vector<std::uint64_t> bits;
  bits.assign((range + 63) / 64, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(v[i] - lo);
    bits[k / 64] |= std::uint64_t{1} << (k % 64);
  }
  std::size_t w = 0;
  for (std::size_t word = 0; word < bits.size(); ++word) {
    for (std::uint64_t b = bits[word]; b != 0; b &= b - 1)
      v[w++] = lo + static_cast<I32>(64 * word + static_cast<std::size_t>(__builtin_ctzll(b)));
  }
  LBMLSM_ASSERT(w == n);  // distinct indices
}

Eigen::Vector3d ShellCoupling::eq13_at(double x, double y, double z, bool* found) const {
  // Candidates from the build positions within D + skin/2: every node within D now is among
  // them while no node moved more than skin/2 since the build (prepare_step() guarantees it).
  thread_local std::vector<I32> candidates;
  double s = 0.0, vx = 0.0, vy = 0.0, vz = 0.0;
  const std::size_t lanes = lanes_;
  const auto add = [&](std::size_t q) {  // q: where load() stored the node's x
    const double dx = pos4_[q] - x, dy = pos4_[q + lanes] - y, dz = pos4_[q + 2 * lanes] - z;
    const double d2 = dx * dx + dy * dy + dz * dz;
    if (d2 <= cutoff2_) {
      const double w = 1.0 / d2;  // Eq. (13)
      s += w;
      vx += w * vel4_[q];
      vy += w * vel4_[q + lanes];
      vz += w * vel4_[q + 2 * lanes];
    }
  };
  if (use_bricks_) {
    // The same candidates by blocks, in the same (ascending slot) order: the same sums.
    thread_local AlignedDoubles lanes_pos;
    const std::size_t m = query_blocks(x, y, z, cutoff_ + 0.5 * skin_, candidates, lanes_pos);
    if (lanes == 8) {
      // A block's d², 1/d² and w v lane-wise (the scalar expressions: no FMA), then summed
      // lane by lane in ascending order over the candidates within D: the sums of add().
      const V8 xv = splat8(x), yv = splat8(y), zv = splat8(z), c2 = splat8(cutoff2_);
      const V8 finite = splat8(std::numeric_limits<double>::max());
      for (std::size_t k = 0; k < m; ++k) {
        const std::size_t base = 24 * static_cast<std::size_t>(candidates[k]);
        const double* q = pos4_.data() + base;
        const double* v = vel4_.data() + base;
        const V8 dx = load8(q) - xv, dy = load8(q + 8) - yv, dz = load8(q + 16) - zv;
        const V8 d2 = dx * dx + dy * dy + dz * dz;
        // Candidates: the lanes query_blocks() left finite.
        unsigned within = within8(d2, c2) & within8(load8(lanes_pos.data() + 24 * k), finite);
        if (within == 0) continue;
        const V8 w = 1.0 / d2;  // Eq. (13)
        const V8 wx = w * load8(v), wy = w * load8(v + 8), wz = w * load8(v + 16);
        for (; within != 0; within &= within - 1) {
          const int l = __builtin_ctz(within);
          s += w[l];
          vx += wx[l];
          vy += wy[l];
          vz += wz[l];
        }
      }
    } else {
      for (std::size_t k = 0; k < m; ++k) {
        const double* p = lanes_pos.data() + 24 * k;
        const std::size_t base = 3 * lanes * static_cast<std::size_t>(candidates[k]);
        for (std::size_t l = 0; l < lanes; ++l)
          if (p[l] != kInf) add(base + l);
      }
    }
  } else {
    query_candidates(x, y, z, cutoff_ + 0.5 * skin_, candidates);
    for (const I32 jj : candidates) add(blocked_[static_cast<std::size_t>(jj)]);
  }
  if (found != nullptr) *found = s > 0.0;
  if (!(s > 0.0)) return Eigen::Vector3d::Zero();
  return Eigen::Vector3d(vx / s, vy / s, vz / s);
}

Eigen::Vector3d ShellCoupling::wall_velocity_at(const Eigen::Vector3d& point, bool* found) const {
  LBMLSM_CHECK(initialized_, "ShellCoupling::wall_velocity_at(): call initialize() first");
  return eq13_at(point.x(), point.y(), point.z(), found);
}

// ---- Verlet lists ------------------------------------------------------------------------------

void ShellCoupling::append_lists(const std::vector<std::int64_t>& which, bool unions) {
  // Lists for the links `which` (ascending), appended to blocks_. Consecutive links of one fluid
  // node form a group: one cell-list query per group (radius + √2/2 around the node), then a
  // filter per link. Groups are split into contiguous blocks, one per thread, and the threads'
  // blocks appended in order: blocks_ is the same for any thread count.
  const std::vector<BoundaryLink>& links = lattice_.boundary_links();
  group_begin_.clear();
  for (std::size_t k = 0; k < which.size(); ++k) {
    if (k == 0 || links[static_cast<std::size_t>(which[k])].node !=
                      links[static_cast<std::size_t>(which[k - 1])].node)
      group_begin_.push_back(static_cast<std::int64_t>(k));
  }
  group_begin_.push_back(static_cast<std::int64_t>(which.size()));
  const auto groups = static_cast<std::int64_t>(group_begin_.size()) - 1;
  const double radius = cutoff_ + 0.5 * skin_;
  const double r2 = radius * radius;
  const int threads = groups > 64 ? std::max(1, omp_get_max_threads()) : 1;
  if (static_cast<int>(thread_lists_.size()) < threads)
    thread_lists_.resize(static_cast<std::size_t>(threads));
  thread_used_.assign(thread_lists_.size(), 0);
  if (unions) {
    if (thread_unions_.size() < thread_lists_.size()) thread_unions_.resize(thread_lists_.size());
    for (ThreadUnions& tu : thread_unions_)  // also those of threads not in this team
      tu.counts.clear(), tu.firsts.clear(), tu.used = 0;
  }
  unions_made_ = unions;
  const auto L = static_cast<std::int64_t>(links.size());
  const std::size_t start = blocks_.size();
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num(), nt = omp_get_num_threads();
    const std::int64_t g0 = groups * t / nt, g1 = groups * (t + 1) / nt;
    // The thread's lists at the front of `blocks`, `used` entries: its size only grows (a
    // resize per link zero-filled what the filter writes next).
    std::vector<I32>& blocks = thread_lists_[static_cast<std::size_t>(t)];
    std::size_t used = 0;
    std::vector<I32> candidates, group_block;
    // With `unions`: the unions of the PerNode groups (build_groups()) of the nodes whose
    // links are all in `which` (a node's new links are all its links, or a full rebuild), in
    // group order, their sizes and first links; `any` marks the blocks of the node's query
    // that one of a group's links kept.
    ThreadUnions* const tu_thread = unions ? &thread_unions_[static_cast<std::size_t>(t)] : nullptr;
    std::size_t union_used = 0;
    std::vector<std::uint8_t> any;
    AlignedDoubles group_pos;  // 24 per block: x, y, z of its 8 lanes
    // lanes_ is 4 or 8: slot / lanes as a shift (a 64-bit division was a tenth of the filter).
    const int lane_bits = lanes_ == 8 ? 3 : 2;
    const std::size_t lane_mask = lanes_ - 1;
    LBMLSM_ASSERT(lanes_ == (std::size_t{1} << lane_bits));
    const V8 r2v = splat8(r2);
    for (std::int64_t g = g0; g < g1; ++g) {
      const std::int64_t k0 = group_begin_[static_cast<std::size_t>(g)];
      const std::int64_t k1 = group_begin_[static_cast<std::size_t>(g + 1)];
      const Eigen::Vector3d r =
          grid_.position(links[static_cast<std::size_t>(which[static_cast<std::size_t>(k0)])].node);
      // The group's candidates (within radius + √2/2 of the node) in their blocks (build
      // positions; a lane that holds no candidate at +inf, beyond any radius), the blocks
      // ascending: by blocks (shell_coupling_bricks.cpp), or node by node and gathered (the
      // same blocks and lanes; blocks ascend with the candidates, since slots ascend with the
      // internal index).
      std::size_t m = 0;
      if (use_bricks_) {
        m = query_blocks(r.x(), r.y(), r.z(), radius + kHalfDiagonal, group_block, group_pos);
      } else {
        query_candidates(r.x(), r.y(), r.z(), radius + kHalfDiagonal, candidates);
        group_block.clear();
        group_pos.clear();
        for (const I32 jj : candidates) {
          const auto j = static_cast<std::size_t>(jj);
          const auto slot = static_cast<std::size_t>(slot_[j]);
          const auto block = static_cast<I32>(slot >> lane_bits);
          if (group_block.empty() || group_block.back() != block) {
            group_block.push_back(block);
            group_pos.resize(group_pos.size() + 24, kInf);
          }
          double* p = group_pos.data() + group_pos.size() - 24 + (slot & lane_mask);
          p[0] = bx_[j], p[8] = by_[j], p[16] = bz_[j];
        }
        m = group_block.size();
      }
      // PerNode groups of this node's links: ⌈n/4⌉ runs of nearly equal size, as
      // build_groups() splits them (the links of one node are consecutive).
      const std::int64_t n = k1 - k0, runs = (n + kGroupLinks - 1) / kGroupLinks;
      std::int64_t run = 0, run_end = k0 + n / runs;
      const std::int64_t first = which[static_cast<std::size_t>(k0)];
      const std::int64_t last = which[static_cast<std::size_t>(k1 - 1)];
      const Index node = links[static_cast<std::size_t>(first)].node;
      ThreadUnions* const tu =
          tu_thread != nullptr && last - first == n - 1 &&
                  (first == 0 || links[static_cast<std::size_t>(first - 1)].node != node) &&
                  (last + 1 == L || links[static_cast<std::size_t>(last + 1)].node != node)
              ? tu_thread
              : nullptr;
      if (tu != nullptr && any.size() < m) any.resize(2 * m);
      if (tu != nullptr) std::fill(any.begin(), any.begin() + static_cast<std::ptrdiff_t>(m), 0);
      for (std::int64_t k = k0; k < k1; ++k) {
        const auto u = static_cast<std::size_t>(which[static_cast<std::size_t>(k)]);
        const Eigen::Vector3d& mid = links[u].midpoint;
        const V8 mx = splat8(mid.x()), my = splat8(mid.y()), mz = splat8(mid.z());
        // The blocks that hold a candidate within radius of the midpoint, ascending, and the
        // number of such candidates: d² is the expression of query_candidates() in each lane
        // (no FMA: -ffp-contract=off), so the list is the one a filter per candidate makes.
        // The other nodes of a listed block are more than D + skin/2 from the midpoint at the
        // build, hence more than D now: they contribute +0, like the candidates beyond D.
        const std::size_t base = used;
        if (blocks.size() < base + m) blocks.resize(2 * (base + m));
        I32* out = blocks.data() + base;
        I32 count = 0, kept = 0;
        for (std::size_t c = 0; c < m; ++c) {
          const double* p = group_pos.data() + 24 * c;
          const V8 dx = load8(p) - mx, dy = load8(p + 8) - my, dz = load8(p + 16) - mz;
          const unsigned in = within8(dx * dx + dy * dy + dz * dz, r2v);
          out[count] = group_block[c];  // kept only if a lane is within (no branch)
          count += in != 0 ? 1 : 0;
          kept += __builtin_popcount(in);
          if (tu != nullptr) any[c] |= in != 0 ? 1 : 0;
        }
        used = base + static_cast<std::size_t>(count);
        block_offset_[u] = static_cast<std::int64_t>(base);
        block_count_[u] = count;
        candidate_count_[u] = kept;
        if (tu != nullptr && k + 1 == run_end) {
          // The group's union: the blocks one of its links kept, ascending (group_block is),
          // i.e. what std::set_union of their lists makes.
          std::vector<I32>& ul = tu->blocks;
          if (ul.size() < union_used + m) ul.resize(2 * (union_used + m));
          std::size_t w = union_used;
          for (std::size_t c = 0; c < m; ++c) {
            ul[w] = group_block[c];  // kept only if marked (no branch)
            w += any[c];
            any[c] = 0;
          }
          tu->counts.push_back(static_cast<I32>(w - union_used));
          tu->firsts.push_back(which[static_cast<std::size_t>(k0 + n * run / runs)]);
          union_used = w;
          ++run;
          run_end = k0 + n * (run + 1) / runs;
        }
      }
    }
    thread_used_[static_cast<std::size_t>(t)] = used;
    if (tu_thread != nullptr) tu_thread->used = union_used;
#pragma omp barrier
#pragma omp single
    {
      // Appended in thread order by one thread: a resize first zero-filled the whole range
      // (44 MB at a rebuild of the paper's shell) before the threads' copies. Room first for
      // the appends until the next compaction (one reallocation, not a doubling per growth
      // and then another for that room, each a copy into fresh pages).
      std::size_t total = start;
      for (int k = 0; k < nt; ++k) total += thread_used_[static_cast<std::size_t>(k)];
      if (blocks_.capacity() < total)
        reserve_for_appends(blocks_, static_cast<std::int64_t>(total - start));
      for (int k = 0; k < nt; ++k) {
        const std::vector<I32>& from = thread_lists_[static_cast<std::size_t>(k)];
        blocks_.insert(blocks_.end(), from.begin(),
                       from.begin() +
                           static_cast<std::ptrdiff_t>(thread_used_[static_cast<std::size_t>(k)]));
      }
    }
    std::size_t base = start;
    for (int k = 0; k < t; ++k) base += thread_used_[static_cast<std::size_t>(k)];
    const std::int64_t k0 = group_begin_[static_cast<std::size_t>(g0)];
    const std::int64_t k1 = group_begin_[static_cast<std::size_t>(g1)];
    for (std::int64_t k = k0; k < k1; ++k)
      block_offset_[static_cast<std::size_t>(which[static_cast<std::size_t>(k)])] +=
          static_cast<std::int64_t>(base);
  }
}

void ShellCoupling::rebuild_lists() {
  // Build positions and the cell list are current (the caller copied them).
  const auto L = static_cast<std::int64_t>(lattice_.boundary_links().size());
  block_offset_.resize(static_cast<std::size_t>(L));
  block_count_.resize(static_cast<std::size_t>(L));
  candidate_count_.resize(static_cast<std::size_t>(L));
  which_.resize(static_cast<std::size_t>(L));
  std::iota(which_.begin(), which_.end(), std::int64_t{0});
  set_link_nodes();
  blocks_.clear();
  append_lists(which_, path_ == MappingPath::PerNode);  // with the groups' unions
  live_blocks_ = static_cast<std::int64_t>(blocks_.size());
  reserve_for_appends(blocks_, live_blocks_);
  if (path_ == MappingPath::PerNode) build_groups(true);
  partition_nodes();
  ++list_rebuilds_;
}

std::int64_t ShellCoupling::update_lists_for_new_links(bool links_changed, bool refresh) {
  // links_changed: the lattice's link origins map the current links to those of the lists;
  // otherwise the links are those of the lists (no fluid node was created or destroyed).
  const std::vector<Index>* origins = links_changed ? &lattice_.link_origins() : nullptr;
  std::swap(old_block_offset_, block_offset_);
  std::swap(old_block_count_, block_count_);
  std::swap(old_candidate_count_, candidate_count_);
  std::swap(old_link_node_, link_node_);
  const auto L = static_cast<std::int64_t>(lattice_.boundary_links().size());
  LBMLSM_ASSERT(origins == nullptr || static_cast<std::int64_t>(origins->size()) == L);
  block_offset_.resize(static_cast<std::size_t>(L));
  block_count_.resize(static_cast<std::size_t>(L));
  candidate_count_.resize(static_cast<std::size_t>(L));
  link_node_.resize(static_cast<std::size_t>(L));
  list_origin_.resize(static_cast<std::size_t>(L));
  const std::vector<BoundaryLink>& links = lattice_.boundary_links();
  which_.clear();
  I32 last_node = -1;
  bool last_near = false;
  for (std::int64_t b = 0; b < L; ++b) {
    const auto u = static_cast<std::size_t>(b);
    Index origin = origins != nullptr ? (*origins)[u] : b;
    const I32 node = origin >= 0 ? old_link_node_[static_cast<std::size_t>(origin)]
                                 : static_cast<I32>(links[u].node);
    link_node_[u] = node;
    if (refresh) {  // a link near a re-based LSM node gets a new list (one test per fluid node)
      if (node != last_node) last_near = near_refreshed_region(node), last_node = node;
      if (last_near) origin = -1;
    }
    list_origin_[u] = origin;
    if (origin >= 0) {  // same (node, direction), same midpoint: the list stays valid
      const auto o = static_cast<std::size_t>(origin);
      block_offset_[u] = old_block_offset_[o];
      block_count_[u] = old_block_count_[o];
      candidate_count_[u] = old_candidate_count_[o];
    } else {
      which_.push_back(b);
    }
  }
  append_lists(which_, path_ == MappingPath::PerNode);  // with the all-new groups' unions
  live_blocks_ = std::accumulate(block_count_.begin(), block_count_.end(), std::int64_t{0});
  // Lists of removed links are garbage in blocks_: compact when they are the majority.
  if (static_cast<std::int64_t>(blocks_.size()) > 2 * live_blocks_ + 4096) compact_lists();
  const auto added = static_cast<std::int64_t>(which_.size());
  if (path_ == MappingPath::PerNode) build_groups(false);  // uses which_ as scratch
  return added;
}

void ShellCoupling::set_link_nodes() {
  const std::vector<BoundaryLink>& links = lattice_.boundary_links();
  const auto L = static_cast<std::int64_t>(links.size());
  link_node_.resize(static_cast<std::size_t>(L));
#pragma omp parallel for schedule(static) if (L > 16384)
  for (std::int64_t b = 0; b < L; ++b)
    link_node_[static_cast<std::size_t>(b)] =
        static_cast<I32>(links[static_cast<std::size_t>(b)].node);
}

void ShellCoupling::reserve_for_appends(std::vector<I32>& v, std::int64_t live) {
  // Appends grow a list array up to 2 live + 4096 entries plus one update's lists before it is
  // compacted; room for that up front, so that it is never reallocated in between. A
  // reallocation copied the whole array into fresh pages (e.g. 18 M entries, 72 MB, at one
  // step of the breathing period), the spikes of the list maintenance.
  // 4 live when below 2.5 live: the live size drifts over a period (links come and go), and
  // each growth copies the array into fresh pages (dear on this VM: docs/performance.md).
  const auto need = static_cast<std::size_t>(2 * live + live / 2 + 4096);
  if (v.capacity() < need) v.reserve(static_cast<std::size_t>(4 * live + 4096));
}

void ShellCoupling::compact_lists() {
  std::vector<I32>& next = blocks_spare_;  // the array of the last compaction: no new pages
  next.clear();
  reserve_for_appends(next, live_blocks_);
  for (std::size_t b = 0; b < block_offset_.size(); ++b) {
    const std::int64_t o = block_offset_[b];
    block_offset_[b] = static_cast<std::int64_t>(next.size());
    next.insert(next.end(), blocks_.begin() + o, blocks_.begin() + o + block_count_[b]);
  }
  blocks_.swap(next);
}

void ShellCoupling::partition_nodes() const {
  // Contiguous ranges of blocks (so that no vector block straddles two threads) with equal
  // numbers of (link, block) evaluations.
  const int threads = std::max(1, omp_get_max_threads());
  const auto nblocks = static_cast<std::size_t>(slots_) / lanes_;
  std::vector<std::int64_t> count(nblocks, 0);
  if (path_ == MappingPath::PerNode) {  // a group's block costs one evaluation per link
    for (std::size_t g = 0; g < group_count_.size(); ++g) {
      const I32* list = group_blocks_.data() + group_offset_[g];
      const std::int64_t links = group_first_[g + 1] - group_first_[g];
      for (I32 k = 0; k < group_count_[g]; ++k) count[static_cast<std::size_t>(list[k])] += links;
    }
  } else {
    for (std::size_t b = 0; b < block_offset_.size(); ++b) {
      const I32* list = blocks_.data() + block_offset_[b];
      for (I32 k = 0; k < block_count_[b]; ++k) ++count[static_cast<std::size_t>(list[k])];
    }
  }
  const std::int64_t total = std::accumulate(count.begin(), count.end(), std::int64_t{0});
  node_split_.assign(static_cast<std::size_t>(threads) + 1, static_cast<std::int64_t>(nblocks));
  node_split_[0] = 0;
  std::int64_t done = 0;
  int t = 1;
  for (std::size_t k = 0; k < nblocks && t < threads; ++k) {
    while (t < threads && done >= total * t / threads)
      node_split_[static_cast<std::size_t>(t++)] = static_cast<std::int64_t>(k);
    done += count[k];
  }
}

std::int64_t ShellCoupling::candidate_pairs() const {
  return std::accumulate(candidate_count_.begin(), candidate_count_.end(), std::int64_t{0});
}

std::int64_t ShellCoupling::candidate_blocks() const {
  return live_blocks_;
}

}  // namespace lbmlsm::fluid
