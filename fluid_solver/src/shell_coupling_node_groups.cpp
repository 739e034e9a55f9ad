// MappingPath::PerNode of ShellCoupling: Eqs. (13) and (16) (paper Sec. II C) evaluated for up to
// kGroupLinks links of one boundary fluid node at a time, over the union of their block lists.
//
// The links of one fluid node r have their midpoints r + e_i/2 within √2/2 of r, so their lists
// (the 2×2×2 bricks of LSM nodes within D + skin/2 of each midpoint at the build) mostly
// coincide. A group loads each brick of the union once: its positions, and for Eq. (13) its
// velocities, or for Eq. (16) its node forces, which it reads and writes once for all the
// group's links instead of once per link.
//
// Same results as MappingPath::Fast, bit for bit:
// - the weight of every (link, node) pair is weights8() of x_j − r_b, the expression of Fast;
// - a brick of the union that a link did not list holds no node within D + skin/2 of its
//   midpoint at the build, hence none within D now: its weights are +0, and adding +0 to a sum
//   (or an FMA with a +0 factor) leaves the sum unchanged (no sum here is ever −0);
// - Eq. (13) sums each link's lanes over the union in ascending brick order, i.e. its own bricks
//   in the order Fast sums them; Eq. (16) adds the group's links to a brick's node forces in
//   ascending link order, and groups are consecutive runs of links in ascending order, so every
//   node still receives its terms in ascending link order.
// The union therefore changes only the work, never the result: results stay independent of the
// thread count and of which Verlet build produced the lists.
//
// Fewer blocks, by the same argument (a block beyond D of every link of the group adds +0):
// - Eq. (16) visits only the blocks of the union that hold a node within D of one of the
//   group's links at this step's positions. Eq. (13) of the same prepare_step() finds them (its
//   lane masks) and lists them: ≈ 82 % of the union at paper scale.
// - Eq. (13) visits a group's "near list": the blocks of the union with a node within
//   D + kNearMargin of one of its links at a snapshot of the positions. While no LSM node has
//   moved more than kNearCheck < kNearMargin from the snapshot, every node within D now is in a
//   listed block (the midpoints are fixed, and the union holds every node within D). Otherwise,
//   or after a rebuild of all unions, Eq. (13) runs over the unions, makes all near lists again
//   (≈ 85 % of the union at paper scale) and takes a new snapshot. A group that got a new union
//   between snapshots (new links) makes its near list from the snapshot positions.
// Both are lists, not branches: a branch per block or per link on its lane mask is taken or not
// in no predictable pattern (≈ 30 % of (link, block) masks are empty, changing every ≈ 3.5
// evaluations) and made both passes 2–2.5× slower (docs/performance.md).
//
// Compiled with -ffp-contract=off (fluid_solver/CMakeLists.txt), as shell_coupling_mapping.cpp.
#include <omp.h>

#include <algorithm>
#include <iterator>
#include <limits>
#include <numeric>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"
#include "mapping_group_kernels.hpp"
#include "mapping_vectors.hpp"

namespace lbmlsm::fluid {

namespace {

using namespace mapping;

constexpr std::int64_t kParallelLinks = 1024;
constexpr std::int64_t kParallelNodes = 4096;
// Links per group: 4 links × 4 accumulators (Σ w, Σ w v) fill half of the 32 AVX-512 registers
// in Eq. (13). A fluid node with more links is split into ⌈n/4⌉ groups of nearly equal size.
// (ShellCoupling::kGroupLinks = 4.)
// Near lists (above), in lattice units: blocks within D + kNearMargin; valid while no LSM node
// moved more than kNearCheck since they were made (the gap covers the rounding of d² and of
// the displacement, both ~1e-15 relative). At the paper's breathing speeds (≤ 0.015 Δx per
// step) a list lasts ≥ 6 steps; a larger margin keeps more blocks (0.25: ≈ 90 %).
constexpr double kNearMargin = 0.1;
constexpr double kNearCheck = 0.09;

/// The near list of the K links at `link`: the blocks of `list` with a node within d2near of
/// one of them at the positions `pos`, ascending, to `near`; returns their number.
std::int32_t near_list(const BoundaryLink* link, std::int64_t links, const std::int32_t* list,
                       std::int32_t count, const double* pos, V8 d2near, std::int32_t* near) {
  std::int32_t nears = 0;
  for (std::int32_t k = 0; k < count; ++k) {
    const double* p = pos + 24 * static_cast<std::size_t>(list[k]);
    const V8 px = load8(p), py = load8(p + 8), pz = load8(p + 16);
    unsigned any = 0;
    for (std::int64_t l = 0; l < links; ++l) {
      const Eigen::Vector3d& m = link[l].midpoint;
      any |= within8(distance2_8(px - splat8(m.x()), py - splat8(m.y()), pz - splat8(m.z())),
                     d2near);
    }
    near[nears] = list[k];
    nears += any != 0 ? 1 : 0;
  }
  return nears;
}

/// eq13_group() for a group of `links` links (1 … 4).
template <bool Near>
std::int32_t eq13_any(std::int64_t links, BoundaryLink* link, double* weight_sum,
                      const std::int32_t* list, std::int32_t count, const double* pos,
                      const double* vel, V8 d2max, std::int32_t* live, V8 d2near,
                      std::int32_t* near, std::int32_t& near_count) {
  switch (links) {
    case 1:
      return eq13_group<1, Near>(link, weight_sum, list, count, pos, vel, d2max, live, d2near,
                                 near, near_count);
    case 2:
      return eq13_group<2, Near>(link, weight_sum, list, count, pos, vel, d2max, live, d2near,
                                 near, near_count);
    case 3:
      return eq13_group<3, Near>(link, weight_sum, list, count, pos, vel, d2max, live, d2near,
                                 near, near_count);
    default:
      return eq13_group<4, Near>(link, weight_sum, list, count, pos, vel, d2max, live, d2near,
                                 near, near_count);
  }
}

}  // namespace

// ---- groups and their lists ---------------------------------------------------------------------

void ShellCoupling::build_groups(bool rebuilt) {
  const std::vector<BoundaryLink>& links = lattice_.boundary_links();
  const auto L = static_cast<std::int64_t>(links.size());
  std::swap(old_group_first_, group_first_);
  std::swap(old_group_offset_, group_offset_);
  std::swap(old_group_count_, group_count_);
  std::swap(old_group_near_count_, group_near_count_);
  // Groups: each fluid node's links (consecutive: the links are ordered by node) in ⌈n/4⌉ runs
  // of nearly equal size.
  // (link_node_: the links' nodes in 4 B each, where reading BoundaryLink::node streamed the
  // whole 96 B-per-link list, ≈ 1 ms per change step after the impact's contact.)
  LBMLSM_ASSERT(static_cast<std::int64_t>(link_node_.size()) == L);
  const I32* node_of = link_node_.data();
  group_first_.clear();
  for (std::int64_t a = 0, b = 0; a < L; a = b) {
    b = a + 1;
    while (b < L && node_of[b] == node_of[a]) ++b;
    const std::int64_t n = b - a, c = (n + kGroupLinks - 1) / kGroupLinks;
    for (std::int64_t k = 0; k < c; ++k) group_first_.push_back(a + n * k / c);
  }
  group_first_.push_back(L);
  const auto G = static_cast<std::int64_t>(group_first_.size()) - 1;
  group_offset_.assign(static_cast<std::size_t>(G), 0);
  group_count_.assign(static_cast<std::size_t>(G), 0);
  // Near lists: a kept union keeps its near list (same offset, same snapshot); a new union
  // gets one from the snapshot positions in the next pass (count −1); new unions for all
  // groups make all of them again.
  group_near_count_.assign(static_cast<std::size_t>(G), -1);
  if (rebuilt || old_group_count_.empty()) near_valid_ = false;

  // A group whose links all survived the last geometry update, as the same run of links that
  // formed one group before, keeps its union (the links kept their lists).
  std::vector<std::int64_t>& todo = which_;  // scratch (append_lists() is done with it)
  todo.clear();
  if (rebuilt && unions_made_) {
    // The full rebuild's append_lists() made every union on the way (the same sets, from the
    // same lists): concatenated in group order, as the threads' unions below would be.
    group_blocks_.clear();
    std::size_t g = 0;
    for (const ThreadUnions& tu : thread_unions_) {
      group_blocks_.insert(group_blocks_.end(), tu.blocks.begin(),
                           tu.blocks.begin() + static_cast<std::ptrdiff_t>(tu.used));
      for (const I32 c : tu.counts) {
        LBMLSM_ASSERT(g < static_cast<std::size_t>(G));
        group_count_[g] = c;
        ++g;
      }
    }
    LBMLSM_CHECK(g == static_cast<std::size_t>(G),
                 "ShellCoupling: the rebuild made " << g << " group unions for " << G << " groups");
    std::int64_t offset = 0;
    for (std::size_t q = 0; q < g; ++q) {
      group_offset_[q] = offset;
      offset += group_count_[q];
    }
    unions_made_ = false;
  } else if (rebuilt || old_group_count_.empty()) {
    group_blocks_.clear();
    todo.resize(static_cast<std::size_t>(G));
    std::iota(todo.begin(), todo.end(), std::int64_t{0});
  } else {
    // Per link, the old link whose list it kept, or −1 (a new link, or a refreshed list):
    // update_lists_for_new_links().
    const std::vector<Index>& origins = list_origin_;
    LBMLSM_ASSERT(static_cast<std::int64_t>(origins.size()) == L);
    // The old group that starts at link o, by a cursor over the old groups: the origins that
    // are not −1 ascend with the link (both lists are sorted by node and direction), where a
    // per-old-link table cost a pass over 8 B per link at every change step.
    const std::size_t old_groups = old_group_first_.size() - 1;
    std::size_t cursor = 0;
    for (std::int64_t g = 0; g < G; ++g) {
      const std::int64_t a = group_first_[static_cast<std::size_t>(g)];
      const std::int64_t size = group_first_[static_cast<std::size_t>(g) + 1] - a;
      const Index o = origins[static_cast<std::size_t>(a)];
      std::int64_t h = -1;
      if (o >= 0) {
        while (cursor < old_groups && old_group_first_[cursor] < o) ++cursor;
        if (cursor < old_groups && old_group_first_[cursor] == o) h = static_cast<std::int64_t>(cursor);
      }
      if (h >= 0 && old_group_first_[static_cast<std::size_t>(h) + 1] - o != size) h = -1;
      for (std::int64_t k = 1; k < size && h >= 0; ++k)
        if (origins[static_cast<std::size_t>(a + k)] != o + k) h = -1;
      if (h >= 0) {
        group_offset_[static_cast<std::size_t>(g)] = old_group_offset_[static_cast<std::size_t>(h)];
        group_count_[static_cast<std::size_t>(g)] = old_group_count_[static_cast<std::size_t>(h)];
        if (near_valid_)
          group_near_count_[static_cast<std::size_t>(g)] =
              old_group_near_count_[static_cast<std::size_t>(h)];
      } else {
        todo.push_back(g);
      }
    }
  }

  // The unions append_lists() made (groups of nodes whose links are all new): by first link,
  // ascending (threads took ascending runs of links).
  pre_first_.clear(), pre_at_.clear();
  if (unions_made_) {
    for (std::size_t q = 0; q < thread_unions_.size(); ++q) {
      const ThreadUnions& tu = thread_unions_[q];
      std::size_t offset = 0;
      for (std::size_t r = 0; r < tu.counts.size(); ++r) {
        pre_first_.push_back(tu.firsts[r]);
        pre_at_.push_back({static_cast<I32>(q), tu.counts[r], offset});
        offset += static_cast<std::size_t>(tu.counts[r]);
      }
    }
    unions_made_ = false;
  }
  // The unions of the other groups, appended to group_blocks_; threads take contiguous runs of
  // `todo` and their results are appended in thread order.
  const auto T = static_cast<std::int64_t>(todo.size());
  const int threads = T > 64 ? std::max(1, omp_get_max_threads()) : 1;
  if (static_cast<int>(thread_blocks_.size()) < threads)
    thread_blocks_.resize(static_cast<std::size_t>(threads));
  const std::size_t start = group_blocks_.size();
#pragma omp parallel num_threads(threads)
  {
    const int t = omp_get_thread_num(), nt = omp_get_num_threads();
    const std::int64_t k0 = T * t / nt, k1 = T * (t + 1) / nt;
    std::vector<I32>& out = thread_blocks_[static_cast<std::size_t>(t)];
    out.clear();
    std::vector<I32> a, b;
    std::vector<std::uint64_t> bits;
    for (std::int64_t k = k0; k < k1; ++k) {
      const auto g = static_cast<std::size_t>(todo[static_cast<std::size_t>(k)]);
      const std::size_t before = out.size();
      group_offset_[g] = static_cast<std::int64_t>(before);
      // Made by append_lists() (the same set, from the same lists)?
      const auto it = std::lower_bound(pre_first_.begin(), pre_first_.end(), group_first_[g]);
      if (it != pre_first_.end() && *it == group_first_[g]) {
        const PreUnion& pre = pre_at_[static_cast<std::size_t>(it - pre_first_.begin())];
        const I32* from = thread_unions_[static_cast<std::size_t>(pre.thread)].blocks.data() +
                          pre.offset;
        out.insert(out.end(), from, from + pre.count);
        group_count_[g] = pre.count;
        continue;
      }
      // The ascending union of the links' ascending lists (what std::set_union of them makes):
      // a bitmap over their common range when it is dense (the lists of one fluid node's links
      // overlap mostly), else pairwise set_union.
      I32 lo = std::numeric_limits<I32>::max(), hi = -1;
      std::size_t total = 0;
      for (std::int64_t u = group_first_[g]; u < group_first_[g + 1]; ++u) {
        const auto c = static_cast<std::size_t>(block_count_[static_cast<std::size_t>(u)]);
        if (c == 0) continue;
        const I32* list = blocks_.data() + block_offset_[static_cast<std::size_t>(u)];
        lo = std::min(lo, list[0]);
        hi = std::max(hi, list[c - 1]);
        total += c;
      }
      const std::size_t range = hi >= lo ? static_cast<std::size_t>(hi - lo) + 1 : 0;
      if (range <= 64 * total) {
        bits.assign((range + 63) / 64, 0);
        for (std::int64_t u = group_first_[g]; u < group_first_[g + 1]; ++u) {
          const I32* list = blocks_.data() + block_offset_[static_cast<std::size_t>(u)];
          for (I32 q = 0; q < block_count_[static_cast<std::size_t>(u)]; ++q) {
            const auto bit = static_cast<std::size_t>(list[q] - lo);
            bits[bit / 64] |= std::uint64_t{1} << (bit % 64);
          }
        }
        for (std::size_t word = 0; word < bits.size(); ++word) {
          for (std::uint64_t m = bits[word]; m != 0; m &= m - 1)
            out.push_back(lo + static_cast<I32>(64 * word +
                                                static_cast<std::size_t>(__builtin_ctzll(m))));
        }
      } else {
        a.clear();
        for (std::int64_t u = group_first_[g]; u < group_first_[g + 1]; ++u) {
          const I32* list = blocks_.data() + block_offset_[static_cast<std::size_t>(u)];
          b.clear();
          std::set_union(a.begin(), a.end(), list,
                         list + block_count_[static_cast<std::size_t>(u)], std::back_inserter(b));
          a.swap(b);
        }
        out.insert(out.end(), a.begin(), a.end());
      }
      group_count_[g] = static_cast<I32>(out.size() - before);
    }
#pragma omp barrier
#pragma omp single
    {
      // Appended in thread order by one thread (a resize first zero-filled the range).
      for (int q = 0; q < nt; ++q) {
        const std::vector<I32>& from = thread_blocks_[static_cast<std::size_t>(q)];
        group_blocks_.insert(group_blocks_.end(), from.begin(), from.end());
      }
    }
    std::size_t base = start;
    for (int q = 0; q < t; ++q) base += thread_blocks_[static_cast<std::size_t>(q)].size();
    for (std::int64_t k = k0; k < k1; ++k)
      group_offset_[static_cast<std::size_t>(todo[static_cast<std::size_t>(k)])] +=
          static_cast<std::int64_t>(base);
  }
  live_group_blocks_ = std::accumulate(group_count_.begin(), group_count_.end(), std::int64_t{0});
  // The live and near lists of Eq. (13) are sized as group_blocks_: the same room for all three.
  for (auto* v : {&group_blocks_, &group_live_, &group_near_})
    reserve_for_appends(*v, live_group_blocks_);
  // Unions of dropped groups are garbage in group_blocks_: compact when they are the majority.
  if (static_cast<std::int64_t>(group_blocks_.size()) > 2 * live_group_blocks_ + 4096) {
    std::vector<I32>& next = group_blocks_spare_;  // the array of the last compaction
    next.clear();
    reserve_for_appends(next, live_group_blocks_);
    for (std::size_t g = 0; g < group_offset_.size(); ++g) {
      const std::int64_t o = group_offset_[g];
      group_offset_[g] = static_cast<std::int64_t>(next.size());
      next.insert(next.end(), group_blocks_.begin() + o,
                  group_blocks_.begin() + o + group_count_[g]);
    }
    group_blocks_.swap(next);
    near_valid_ = false;  // the offsets moved
  }
}

std::int64_t ShellCoupling::evaluated_blocks() const {
  if (path_ != MappingPath::PerNode) return live_blocks_;
  std::int64_t total = 0;
  for (std::size_t g = 0; g < group_count_.size(); ++g) {
    const I32 near = group_near_count_.empty() ? -1 : group_near_count_[g];
    total += (group_first_[g + 1] - group_first_[g]) *
             (near_used_ && near >= 0 ? near : group_count_[g]);
  }
  return total;
}

std::int64_t ShellCoupling::scattered_blocks() const {
  if (path_ != MappingPath::PerNode) return evaluated_blocks();
  std::int64_t total = 0;
  for (std::size_t g = 0; g < group_live_count_.size(); ++g)
    total += (group_first_[g + 1] - group_first_[g]) * group_live_count_[g];
  return total;
}

// ---- Eq. (13) -----------------------------------------------------------------------------------

double ShellCoupling::near_displacement2() const {
  // Largest |x − x_near|² over the slots (padding: +inf − +inf is NaN, which the comparison
  // skips); the maximum is exact, so it does not depend on the thread count.
  const std::int64_t blocks = slots_ / 8;
  const double* p = pos4_.data();
  const double* q = near_pos4_.data();
  double max_e2 = 0.0;
#pragma omp parallel for schedule(static) reduction(max : max_e2) if (blocks > kParallelNodes / 8)
  for (std::int64_t b = 0; b < blocks; ++b) {
    const std::size_t j = 24 * static_cast<std::size_t>(b);
#pragma omp simd reduction(max : max_e2)
    for (int l = 0; l < 8; ++l) {
      const double ex = p[j + l] - q[j + l], ey = p[j + 8 + l] - q[j + 8 + l];
      const double ez = p[j + 16 + l] - q[j + 16 + l];
      const double e2 = ex * ex + ey * ey + ez * ez;
      max_e2 = e2 > max_e2 ? e2 : max_e2;
    }
  }
  return max_e2;
}

void ShellCoupling::wall_velocities_per_node() {
  std::vector<BoundaryLink>& links = lattice_.boundary_links();
  const auto L = static_cast<std::int64_t>(links.size());
  const auto G = static_cast<std::int64_t>(group_count_.size());
  LBMLSM_ASSERT(group_first_.back() == L);
  const double* pos = pos4_.data();
  const double* vel = vel4_.data();
  const V8 d2max = splat8(cutoff2_);
  const V8 d2near = splat8((cutoff_ + kNearMargin) * (cutoff_ + kNearMargin));
  // The live and near lists sit at the offsets of the unions, in arrays of the same size.
  group_live_.resize(group_blocks_.size());
  group_live_count_.resize(static_cast<std::size_t>(G));
  group_near_.resize(group_blocks_.size());
  near_used_ = near_valid_ && near_displacement2() <= kNearCheck * kNearCheck;
  if (!near_used_) {  // made again below, at these positions
    near_pos4_.assign(pos4_.begin(), pos4_.end());
    ++near_builds_;
  }
  const bool near_used = near_used_;
#pragma omp parallel for schedule(static) if (L > kParallelLinks)
  for (std::int64_t g = 0; g < G; ++g) {
    const auto u = static_cast<std::size_t>(g);
    const auto first = static_cast<std::size_t>(group_first_[u]);
    const std::int64_t size = group_first_[u + 1] - group_first_[u];
    BoundaryLink* link = links.data() + first;
    double* sums = weight_sum_.data() + first;
    I32* live = group_live_.data() + group_offset_[u];
    I32* near = group_near_.data() + group_offset_[u];
    if (near_used) {
      if (group_near_count_[u] < 0)  // a new union: its near list at the snapshot positions
        group_near_count_[u] =
            near_list(link, size, group_blocks_.data() + group_offset_[u], group_count_[u],
                      near_pos4_.data(), d2near, near);
      I32 unused = 0;
      group_live_count_[u] = eq13_any<false>(size, link, sums, near, group_near_count_[u], pos,
                                             vel, d2max, live, d2near, nullptr, unused);
    } else {
      const I32* list = group_blocks_.data() + group_offset_[u];
      group_live_count_[u] = eq13_any<true>(size, link, sums, list, group_count_[u], pos, vel,
                                            d2max, live, d2near, near, group_near_count_[u]);
    }
  }
  near_valid_ = true;
}

// ---- Eq. (16) -----------------------------------------------------------------------------------

void ShellCoupling::scatter_per_node() const {
  // As scatter_fast(): thread t adds only to its blocks [lo, hi), groups in ascending order,
  // each over the blocks its Eq. (13) of this step found within D (the others add +0).
  const std::vector<BoundaryLink>& links = lattice_.boundary_links();
  const auto L = static_cast<std::int64_t>(links.size());
  const auto G = static_cast<std::int64_t>(group_count_.size());
  const double* pos = pos4_.data();
  double* f4 = force4_.data();
  const V8 d2max = splat8(cutoff2_);
  const int threads = static_cast<int>(node_split_.size()) - 1;
  const bool parallel = threads > 1 && n_ > kParallelNodes && L > kParallelLinks;
#pragma omp parallel num_threads(parallel ? threads : 1)
  {
    I32 lo = 0, hi = 0;
    thread_blocks_range(omp_get_thread_num(), parallel, lo, hi);
    std::fill(f4 + 24 * static_cast<std::size_t>(lo), f4 + 24 * static_cast<std::size_t>(hi), 0.0);
    for (std::int64_t g = 0; g < G; ++g) {
      const auto u = static_cast<std::size_t>(g);
      const BlockSpan span =
          blocks_within(group_live_.data() + group_offset_[u], group_live_count_[u], lo, hi);
      if (span.empty()) continue;
      const auto first = static_cast<std::size_t>(group_first_[u]);
      const BoundaryLink* link = links.data() + first;
      const double *gx = gx_.data() + first, *gy = gy_.data() + first, *gz = gz_.data() + first;
      switch (group_first_[u + 1] - group_first_[u]) {
        case 1:
          eq16_group<1>(link, gx, gy, gz, span, pos, f4, d2max);
          break;
        case 2:
          eq16_group<2>(link, gx, gy, gz, span, pos, f4, d2max);
          break;
        case 3:
          eq16_group<3>(link, gx, gy, gz, span, pos, f4, d2max);
          break;
        default:
          eq16_group<4>(link, gx, gy, gz, span, pos, f4, d2max);
          break;
      }
    }
  }
}

}  // namespace lbmlsm::fluid
