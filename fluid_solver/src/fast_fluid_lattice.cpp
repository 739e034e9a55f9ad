#include "lbmlsm/fluid/fast_fluid_lattice.hpp"

#include <omp.h>
#include <sys/mman.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <new>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm::fluid {

namespace {

constexpr int Q = D3Q19::Q;
constexpr auto opp(int i) {
  return D3Q19::opposite[static_cast<std::size_t>(i)];
}

constexpr Index kParallelThreshold = FastFluidLattice::parallel_threshold;

// Ladd's collision, Eqs. (5)–(6), in moment space on `count` consecutive nodes. Exactly the
// formulas of collide() in collision.cpp, expanded for D3Q19 with c_f² = 1/3:
//   f_i* = a_i [A + 3 j·e_i + (9/2) S:e_i e_i],  A = ρ − (3/2) tr S,  S = ρvv + Π^neq*.
// In place: p[k][n] holds the incoming f_k of node n and receives f_opposite(k)*(n). In both AA
// layouts an update writes f_i* exactly where f_opposite(i) was read (even steps: slot opp(i) of
// r; odd steps: slot i of r + e_i, where f_opposite(i) came from), so one set of 19 pointers
// serves both directions. That halves the pointers the loop keeps live (38 → 19), most of which
// the compiler had to reload from the stack at every vector iteration. Different n touch
// disjoint memory, which `omp simd` asserts; each iteration reads all 19 values before writing.
void collide_block(double* const* p, Index begin, Index end, double omega, double omega_bulk) {
  double* const r0 = p[0];
  double* const r1 = p[1];
  double* const r2 = p[2];
  double* const r3 = p[3];
  double* const r4 = p[4];
  double* const r5 = p[5];
  double* const r6 = p[6];
  double* const r7 = p[7];
  double* const r8 = p[8];
  double* const r9 = p[9];
  double* const r10 = p[10];
  double* const r11 = p[11];
  double* const r12 = p[12];
  double* const r13 = p[13];
  double* const r14 = p[14];
  double* const r15 = p[15];
  double* const r16 = p[16];
  double* const r17 = p[17];
  double* const r18 = p[18];
  // f_i* goes to the slot of f_opposite(i) (D3Q19::opposite pairs 2m−1 with 2m).
  static_assert(D3Q19::opposite[0] == 0 && D3Q19::opposite[1] == 2 && D3Q19::opposite[3] == 4 &&
                D3Q19::opposite[5] == 6 && D3Q19::opposite[7] == 8 && D3Q19::opposite[9] == 10 &&
                D3Q19::opposite[11] == 12 && D3Q19::opposite[13] == 14 &&
                D3Q19::opposite[15] == 16 && D3Q19::opposite[17] == 18);
  double* const w0 = r0;
  double* const w1 = r2;
  double* const w2 = r1;
  double* const w3 = r4;
  double* const w4 = r3;
  double* const w5 = r6;
  double* const w6 = r5;
  double* const w7 = r8;
  double* const w8 = r7;
  double* const w9 = r10;
  double* const w10 = r9;
  double* const w11 = r12;
  double* const w12 = r11;
  double* const w13 = r14;
  double* const w14 = r13;
  double* const w15 = r16;
  double* const w16 = r15;
  double* const w17 = r18;
  double* const w18 = r17;
  const double third = 1.0 / 3.0;
  const double w_rest = 1.0 / 3.0, w_axis = 1.0 / 18.0, w_diag = 1.0 / 36.0;
#pragma omp simd
  for (Index n = begin; n < end; ++n) {
    const double f0 = r0[n], f1 = r1[n], f2 = r2[n], f3 = r3[n], f4 = r4[n], f5 = r5[n];
    const double f6 = r6[n], f7 = r7[n], f8 = r8[n], f9 = r9[n], f10 = r10[n], f11 = r11[n];
    const double f12 = r12[n], f13 = r13[n], f14 = r14[n], f15 = r15[n], f16 = r16[n];
    const double f17 = r17[n], f18 = r18[n];
    // Eq. (2): ρ, j and Π. Direction table in d3q19.hpp.
    const double s78 = f7 + f8, s910 = f9 + f10, s1112 = f11 + f12, s1314 = f13 + f14;
    const double s1516 = f15 + f16, s1718 = f17 + f18;
    const double pxx = f1 + f2 + s78 + s910 + s1112 + s1314;
    const double pyy = f3 + f4 + s78 + s910 + s1516 + s1718;
    const double pzz = f5 + f6 + s1112 + s1314 + s1516 + s1718;
    const double pxy = s78 - s910, pxz = s1112 - s1314, pyz = s1516 - s1718;
    const double rho = f0 + (pxx + pyy + pzz) - (s78 + s910 + s1112 + s1314 + s1516 + s1718);
    const double d78 = f7 - f8, d910 = f9 - f10, d1112 = f11 - f12, d1314 = f13 - f14;
    const double d1516 = f15 - f16, d1718 = f17 - f18;
    const double jx = f1 - f2 + d78 + d910 + d1112 + d1314;
    const double jy = f3 - f4 + d78 - d910 + d1516 + d1718;
    const double jz = f5 - f6 + d1112 - d1314 + d1516 - d1718;
    const double inv_rho = 1.0 / rho;
    // ρvv = jj/ρ; Π^neq = Π − (ρ c_f² I + ρvv), Eq. (4).
    const double uxx = jx * jx * inv_rho, uyy = jy * jy * inv_rho, uzz = jz * jz * inv_rho;
    const double uxy = jx * jy * inv_rho, uxz = jx * jz * inv_rho, uyz = jy * jz * inv_rho;
    const double nxx = pxx - rho * third - uxx;
    const double nyy = pyy - rho * third - uyy;
    const double nzz = pzz - rho * third - uzz;
    const double tr3 = (nxx + nyy + nzz) * third;
    // Eq. (5): deviatoric part relaxed with 1+λ, trace with 1+λ_B; S = ρvv + Π^neq*.
    const double iso = omega_bulk * tr3;
    const double sxx = uxx + omega * (nxx - tr3) + iso;
    const double syy = uyy + omega * (nyy - tr3) + iso;
    const double szz = uzz + omega * (nzz - tr3) + iso;
    const double sxy = uxy + omega * (pxy - uxy);
    const double sxz = uxz + omega * (pxz - uxz);
    const double syz = uyz + omega * (pyz - uyz);
    // Eq. (6).
    const double A = rho - 1.5 * (sxx + syy + szz);
    const double jx3 = 3.0 * jx, jy3 = 3.0 * jy, jz3 = 3.0 * jz;
    const double cx = A + 4.5 * sxx, cy = A + 4.5 * syy, cz = A + 4.5 * szz;
    const double qxy = A + 4.5 * (sxx + syy), qxz = A + 4.5 * (sxx + szz);
    const double qyz = A + 4.5 * (syy + szz);
    const double txy = 9.0 * sxy, txz = 9.0 * sxz, tyz = 9.0 * syz;
    w0[n] = w_rest * A;
    w1[n] = w_axis * (cx + jx3);
    w2[n] = w_axis * (cx - jx3);
    w3[n] = w_axis * (cy + jy3);
    w4[n] = w_axis * (cy - jy3);
    w5[n] = w_axis * (cz + jz3);
    w6[n] = w_axis * (cz - jz3);
    w7[n] = w_diag * (qxy + txy + jx3 + jy3);
    w8[n] = w_diag * (qxy + txy - jx3 - jy3);
    w9[n] = w_diag * (qxy - txy + jx3 - jy3);
    w10[n] = w_diag * (qxy - txy - jx3 + jy3);
    w11[n] = w_diag * (qxz + txz + jx3 + jz3);
    w12[n] = w_diag * (qxz + txz - jx3 - jz3);
    w13[n] = w_diag * (qxz - txz + jx3 - jz3);
    w14[n] = w_diag * (qxz - txz - jx3 + jz3);
    w15[n] = w_diag * (qyz + tyz + jy3 + jz3);
    w16[n] = w_diag * (qyz + tyz - jy3 - jz3);
    w17[n] = w_diag * (qyz - tyz + jy3 - jz3);
    w18[n] = w_diag * (qyz - tyz - jy3 + jz3);
  }
}

// Software prefetch for the 19 streams: the hardware prefetchers do not keep 19 read/write
// streams per core in flight. Prefetching every cache line of each stream kPrefetchAhead nodes
// ahead, into L2 (prefetcht2, locality hint 1), raised 256³ from ~110–120 to ~155–170 MLUPS on
// the development machine (2 Zen 4 cores; t0/t1/nta hints and write prefetches were slower, and
// 512 or more nodes ahead fell back to ~120–145). "Ahead" counts fluid nodes along the thread's
// segments (StreamPrefetcher), so short runs do not fetch the non-fluid nodes after them.
constexpr Index kPrefetchBlock = 64;   // nodes per prefetch burst (8 cache lines per stream)
constexpr Index kPrefetchAhead = 384;  // fluid nodes ahead, = 48 cache lines per stream

/// Walks a thread's segments ahead of the collision and prefetches the cache lines of the 19
/// streams the collision will read (and, in place, write) there, and the slot each of those
/// segments' links will write (Eq. 12): slot i of the wall node r + e_i after an even step, slot
/// opposite(i) of r after an odd one. That slot lies outside the lines the collision of the same
/// step touches around r, so without the prefetch its line is a demand miss of the link pass
/// (measured: prefetching it took the sphere's step from 7.77 to 7.02 and from 6.93 to 6.41 ms
/// CPU, alternated in one process on a loaded machine). Prefetches never fault, so the exact
/// line coverage at segment ends does not matter for correctness.
template <class Segment>
class StreamPrefetcher {
 public:
  /// Segments [first, last) of `segments`; `links`, sorted by node, from the first link of
  /// segment `first` on (`link_count` of them up to the end of the list).
  StreamPrefetcher(const Segment* segments, std::size_t first, std::size_t last,
                   const double* data, std::size_t stride, bool odd, const BoundaryLink* links,
                   std::size_t link_count)
      : segments_(segments), s_(first), last_(last), data_(data), stride_(stride), odd_(odd),
        links_(links), link_count_(link_count) {
    if (s_ < last_) p_ = segments_[s_].begin;
  }
  /// Prefetches the next `count` fluid nodes of the sequence and the links of those nodes.
  void advance(Index count) {
    while (count > 0 && s_ < last_) {
      const auto& seg = segments_[s_];
      const Index end = std::min(seg.end, p_ + count);
      for (int k = 0; k < Q; ++k) {
        // Odd steps read stream k at r + e_k (slot k of the neighbour), even steps at r.
        const Index shift = odd_ ? seg.offset[static_cast<std::size_t>(k)] : 0;
        const double* base = data_ + static_cast<std::size_t>(k) * stride_ + shift;
        const auto first_line = reinterpret_cast<std::uintptr_t>(base + p_) & ~std::uintptr_t{63};
        const auto last_byte = reinterpret_cast<std::uintptr_t>(base + end) - 1;
        for (std::uintptr_t line = first_line; line <= last_byte; line += 64)
          __builtin_prefetch(reinterpret_cast<const void*>(line), 0, 1);
      }
      // The links of these nodes: write prefetch (prefetchw) of the slot the link pass writes.
      for (; link_ < link_count_ && links_[link_].node < end; ++link_) {
        const BoundaryLink& l = links_[link_];
        const double* target =
            odd_ ? data_ + static_cast<std::size_t>(opp(l.direction)) * stride_ + l.node
                 : data_ + static_cast<std::size_t>(l.direction) * stride_ + l.wall_node;
        __builtin_prefetch(target, 1, 1);
      }
      count -= end - p_;
      p_ = end;
      if (p_ == seg.end && ++s_ < last_) p_ = segments_[s_].begin;
    }
  }

 private:
  const Segment* segments_;
  std::size_t s_, last_;
  Index p_ = 0;
  const double* data_;
  std::size_t stride_;
  bool odd_;
  const BoundaryLink* links_;
  std::size_t link_count_;
  std::size_t link_ = 0;
};

}  // namespace

void FastFluidLattice::FreeDeleter::operator()(double* p) const {
  std::free(p);
}

FastFluidLattice::FastFluidLattice(const Grid& grid, double reference_density,
                                   const RelaxationParameters& relaxation)
    : FluidLattice(grid, reference_density, relaxation) {
  const Index n = grid.size();
  // Rows of f[i] are padded to a multiple of 8 doubles (64-byte aligned) plus 73 cache lines:
  // an odd number of lines, so that for power-of-two lattices the 19 streams start at different
  // offsets within a page, and more than the prefetch reach, so that prefetch addresses stay
  // inside the allocation.
  static_assert(8 * 73 >= kPrefetchAhead + kPrefetchBlock);
  stride_ = (static_cast<std::size_t>(n) + 7) / 8 * 8 + 8 * 73;
  constexpr std::size_t kHugePage = std::size_t{2} << 20;
  const std::size_t bytes = (Q * stride_ * sizeof(double) + kHugePage - 1) / kHugePage * kHugePage;
  auto* p = static_cast<double*>(std::aligned_alloc(kHugePage, bytes));
  if (p == nullptr) throw std::bad_alloc();
  data_.reset(p);
  // 19 streams over a large array: transparent huge pages reduce TLB misses (advice only).
  madvise(p, bytes, MADV_HUGEPAGE);

  for (int i = 0; i < Q; ++i)
    rest_[static_cast<std::size_t>(i)] = reference_density * D3Q19::a[static_cast<std::size_t>(i)];
  // The link passes' per-direction constants, each rounded exactly as the expressions of
  // Eqs. (12), (15) it replaces: 6 ρ_0 a_i is (6 ρ_0) a_i, and so on (left to right).
  for (int i = 0; i < Q; ++i) {
    const auto u = static_cast<std::size_t>(i);
    LinkDirection& d = link_directions_[u];
    for (int c = 0; c < 3; ++c) d.e[c] = D3Q19::e[u][static_cast<std::size_t>(c)];
    d.bounce = 6.0 * reference_density * D3Q19::a[u];
    d.half_bounce = 3.0 * reference_density * D3Q19::a[u];
    d.twice_rest = 2.0 * rest_[u];
    d.row = u * stride_;
    d.row_opposite = static_cast<std::size_t>(opp(i)) * stride_;
  }
  // First touch: the static node partition matches the partition used by the steps on a fully
  // fluid lattice, so each thread's pages are local to it on a multi-socket machine.
  const double* rest = rest_.data();
  double* data = data_.get();
  const std::size_t stride = stride_;
#pragma omp parallel for schedule(static) if (n > kParallelThreshold)
  for (Index node = 0; node < n; ++node) {
    for (int i = 0; i < Q; ++i) data[static_cast<std::size_t>(i) * stride + node] = rest[i];
  }
  for (int i = 0; i < Q; ++i) {
    for (std::size_t k = static_cast<std::size_t>(n); k < stride_; ++k) {
      data[static_cast<std::size_t>(i) * stride + k] = 0.0;
    }
  }
  // The rows each block of the fused moments reads (do_step_with_moments()). After a step, the
  // moments of node r read the slots that the collisions of its neighbours r − e_i wrote (or the
  // link pass of r itself, where r − e_i is a wall node): rows (y + dy, z + dz), |dy|, |dz| ≤ 1.
  const Index nx = grid.nx(), ny = grid.ny(), nz = grid.nz();
  constexpr Index kBlock = FluidMoments::kBlock;
  block_rows_.resize(static_cast<std::size_t>((n + kBlock - 1) / kBlock));
  for (std::size_t b = 0; b < block_rows_.size(); ++b) {
    const Index begin = static_cast<Index>(b) * kBlock, end = std::min(n, begin + kBlock);
    Index low = ny * nz, high = -1;
    bool wraps = false;
    for (Index row = begin / nx; row <= (end - 1) / nx; ++row) {
      const Index y = row % ny, z = row / ny;
      wraps = wraps || z == 0 || z == nz - 1;
      for (Index dz = -1; dz <= 1; ++dz)
        for (Index dy = -1; dy <= 1; ++dy) {
          const Index r = (y + dy + ny) % ny + ny * ((z + dz + nz) % nz);
          low = std::min(low, r), high = std::max(high, r);
        }
    }
    block_rows_[b] = wraps ? std::array<Index, 2>{-1, ny * nz} : std::array<Index, 2>{low, high};
  }
  block_partial_.resize(block_rows_.size());
  block_done_.assign(block_rows_.size(), 0);
  update_geometry();
}

FastFluidLattice::~FastFluidLattice() = default;

std::size_t FastFluidLattice::slot_of(Index node, int i) const {
  if (!swapped_) return static_cast<std::size_t>(i) * stride_ + static_cast<std::size_t>(node);
  // Swapped layout: f_i(r) is in slot opposite(i) of r − e_i = r + e_opposite(i).
  const int k = opp(i);
  return static_cast<std::size_t>(k) * stride_ + static_cast<std::size_t>(grid_.neighbour(node, k));
}

void FastFluidLattice::get_distributions(Index node, double* f) const {
  check_fluid(node, "get_distributions");
  for (int i = 0; i < Q; ++i) f[i] = data_[slot_of(node, i)];
}

void FastFluidLattice::set_distributions(Index node, const double* f) {
  check_fluid(node, "set_distributions");
  for (int i = 0; i < Q; ++i) data_[slot_of(node, i)] = f[i];
}

void FastFluidLattice::add_row_segments(int y, int z, std::vector<Segment>& out) const {
  const int nx = grid_.nx();
  const auto add = [&](int x0, int x1) {  // fluid nodes x0..x1-1 of row (y, z)
    Segment s;
    const Index first = grid_.index(x0, y, z);
    s.begin = first;
    s.end = first + (x1 - x0);
    for (int i = 0; i < Q; ++i) {
      const auto& e = D3Q19::e[static_cast<std::size_t>(i)];
      s.offset[static_cast<std::size_t>(i)] =
          grid_.wrapped_index(x0 + e[0], y + e[1], z + e[2]) - first;
    }
    out.push_back(s);
  };
  const Index row = grid_.index(0, y, z);
  int x = 0;
  while (x < nx) {
    if (node_type(row + x) != NodeType::FLUID) {
      ++x;
      continue;
    }
    int end = x;
    while (end < nx && node_type(row + end) == NodeType::FLUID) ++end;
    // Offsets are constant only away from the periodic x faces: split off x = 0 and nx − 1.
    int a = x, b = end;
    if (a == 0) {
      add(0, 1);
      a = 1;
    }
    const bool last = (b == nx && a < b);
    if (last) b = nx - 1;
    if (a < b) add(a, b);
    if (last) add(nx - 1, nx);
    x = end;
  }
}

void FastFluidLattice::on_geometry_changed() {
  segments_.clear();
  for (int z = 0; z < grid_.nz(); ++z) {
    for (int y = 0; y < grid_.ny(); ++y) add_row_segments(y, z, segments_);
  }
  partition_threads_ = 0;  // re-balance at the next step
}

void FastFluidLattice::on_geometry_changed_incremental(const std::vector<Index>& changed_nodes) {
  // A segment depends only on the node types of its own x-row: rebuild the rows that contain a
  // changed node and keep the others (segments are ordered by row, then x).
  const Index nx = grid_.nx();
  changed_rows_.clear();
  for (const Index node : changed_nodes) {
    const Index row = node / nx;
    if (changed_rows_.empty() || changed_rows_.back() != row) changed_rows_.push_back(row);
  }  // changed_nodes is sorted, so the rows are too
  std::swap(segments_, scratch_segments_);
  segments_.clear();
  const std::vector<Segment>& old = scratch_segments_;
  std::size_t o = 0;
  for (const Index row : changed_rows_) {
    while (o < old.size() && old[o].begin / nx < row) segments_.push_back(old[o++]);
    while (o < old.size() && old[o].begin / nx == row) ++o;
    const Index y = row % grid_.ny(), z = row / grid_.ny();
    add_row_segments(static_cast<int>(y), static_cast<int>(z), segments_);
  }
  while (o < old.size()) segments_.push_back(old[o++]);
  partition_threads_ = 0;  // re-balance at the next step
}

void FastFluidLattice::partition_threads(int threads) {
  // Contiguous blocks of segments with (nearly) equal work: fluid nodes, plus for each segment
  // the mean number of links per segment (a link costs about a third of a node's 304 bytes in
  // struct traffic, plus its two slots; on a sphere most rows end in a similar number of links).
  // Any partition gives the same result: each node and each link is computed by one thread.
  thread_begin_.assign(static_cast<std::size_t>(threads) + 1, segments_.size());
  thread_begin_[0] = 0;
  const auto segments = static_cast<Index>(segments_.size());
  const Index per_segment = segments > 0 ? static_cast<Index>(links_.size()) / segments : 0;
  const Index total = fluid_node_count() + per_segment * segments;
  Index done = 0;
  int t = 1;
  for (std::size_t s = 0; s < segments_.size() && t < threads; ++s) {
    while (t < threads && done >= total * t / threads)
      thread_begin_[static_cast<std::size_t>(t++)] = s;
    done += segments_[s].end - segments_[s].begin + per_segment;
  }
  partition_threads_ = threads;
}

void FastFluidLattice::step_segments(std::size_t first, std::size_t last, bool odd,
                                     MomentsCursor* moments) {
  const double omega = 1.0 + relaxation_.lambda, omega_bulk = 1.0 + relaxation_.lambda_bulk;
  double* data = data_.get();
  // p[k]: where the collision reads f_k and writes f_opposite(k)* (collide_block). Even steps,
  // natural layout in, swapped out: slot k of r.
  std::array<double*, Q> p{};
  if (!odd) {
    for (int k = 0; k < Q; ++k)
      p[static_cast<std::size_t>(k)] = data + static_cast<std::size_t>(k) * stride_;
  }
  // links_ is sorted by node and every link's node lies in one segment: the links of segment s
  // are the next ones with node < end. The first link of this thread's range by bisection (no
  // per-segment link index to maintain when the geometry changes).
  std::size_t link = 0;
  if (first < last) {
    const Index begin = segments_[first].begin;
    link = static_cast<std::size_t>(
        std::partition_point(links_.begin(), links_.end(),
                             [begin](const BoundaryLink& l) { return l.node < begin; }) -
        links_.begin());
  }
  StreamPrefetcher<Segment> prefetch(segments_.data(), first, last, data, stride_, odd,
                                     links_.data() + link, links_.size() - link);
  prefetch.advance(kPrefetchAhead);
  for (std::size_t s = first; s < last; ++s) {
    const Segment& seg = segments_[s];
    if (odd) {
      // Swapped layout in, natural layout out: f_k(r) is gathered from slot opposite(k) of
      // r − e_k = r + e_opposite(k); f_i*(r) is scattered to slot i of r + e_i (streaming,
      // Eq. 1), which is where f_opposite(i) was gathered from.
      for (int k = 0; k < Q; ++k) {
        const auto o = static_cast<std::size_t>(opp(k));
        p[static_cast<std::size_t>(k)] = data + o * stride_ + seg.offset[o];
      }
    }
    for (Index b = seg.begin; b < seg.end; b += kPrefetchBlock) {
      const Index e = std::min(seg.end, b + kPrefetchBlock);
      prefetch.advance(e - b);
      collide_block(p.data(), b, e, omega, omega_bulk);
    }
    std::size_t link_end = link;
    while (link_end < links_.size() && links_[link_end].node < seg.end) ++link_end;
    if (odd) {
      links_after_odd(link, link_end);
    } else {
      links_after_even(link, link_end);
    }
    link = link_end;
    // Every row below the next segment's is finished (by this thread, within the cursor's rows).
    if (moments != nullptr && s + 1 < last) moments_up_to(*moments, segments_[s + 1].begin / grid_.nx());
  }
  if (moments != nullptr) moments_up_to(*moments, moments->high_row);
}

void FastFluidLattice::moments_up_to(MomentsCursor& cursor, Index done_row) {
  while (cursor.next < cursor.end) {
    const auto b = static_cast<std::size_t>(cursor.next);
    const std::array<Index, 2>& rows = block_rows_[b];
    if (rows[0] > cursor.low_row && rows[1] < cursor.high_row) {
      // Blocks in order: a block not ready yet waits (later blocks read later rows, up to the
      // y wrap of a plane's first row, which only delays them).
      if (rows[1] >= done_row) return;
      block_partial_[b] = block_moments(cursor.next, cursor.swapped);
      block_done_[b] = 1;
    }  // else it reads another thread's rows, or wraps in z: after the barrier
    ++cursor.next;
  }
}

void FastFluidLattice::links_after_even(std::size_t link_begin, std::size_t link_end) {
  // f_i*(r) sits in slot opposite(i) of r. Bounce it back (Eq. 12) into slot i of the wall node,
  // where the odd step gathers the incoming f_opposite(i)(r) from. The wall node is not fluid,
  // so no collision of this step touches that slot, and it belongs to this link alone.
  double* const data = data_.get();
  const LinkDirection* const table = link_directions_.data();
  for (std::size_t l = link_begin; l < link_end; ++l) {
    BoundaryLink& link = links_[l];
    const LinkDirection& d = table[link.direction];
    const double e_dot_v = d.e[0] * link.wall_velocity.x() + d.e[1] * link.wall_velocity.y() +
                           d.e[2] * link.wall_velocity.z();
    const double f_star = data[d.row_opposite + static_cast<std::size_t>(link.node)];
    data[d.row + static_cast<std::size_t>(link.wall_node)] =
        f_star - d.bounce * e_dot_v;  // Eq. (12), 1/c_f² = 3
    // Eqs. (14)–(15).
    const double magnitude = 2.0 * (f_star - d.half_bounce * e_dot_v) - d.twice_rest;
    link.force = magnitude * Eigen::Vector3d(d.e[0], d.e[1], d.e[2]);
  }
}

void FastFluidLattice::links_after_odd(std::size_t link_begin, std::size_t link_end) {
  // The odd step scattered f_i*(r) into slot i of the wall node (this segment's collision, just
  // before); bounce it back (Eq. 12) into slot opposite(i) of r, the natural place of
  // f_opposite(i)(r, t+1). Only the wall node r + e_i would gather from or scatter to that slot,
  // and it is not fluid: no collision of this step touches it.
  double* const data = data_.get();
  const LinkDirection* const table = link_directions_.data();
  for (std::size_t l = link_begin; l < link_end; ++l) {
    BoundaryLink& link = links_[l];
    const LinkDirection& d = table[link.direction];
    const double e_dot_v = d.e[0] * link.wall_velocity.x() + d.e[1] * link.wall_velocity.y() +
                           d.e[2] * link.wall_velocity.z();
    const double f_star = data[d.row + static_cast<std::size_t>(link.wall_node)];
    data[d.row_opposite + static_cast<std::size_t>(link.node)] =
        f_star - d.bounce * e_dot_v;  // Eq. (12)
    const double magnitude = 2.0 * (f_star - d.half_bounce * e_dot_v) - d.twice_rest;
    link.force = magnitude * Eigen::Vector3d(d.e[0], d.e[1], d.e[2]);  // Eqs. (14)–(15)
  }
}

void FastFluidLattice::do_step() { sweep(nullptr); }

bool FastFluidLattice::do_step_with_moments(FluidMoments& moments) {
  sweep(&moments);
  return true;
}

void FastFluidLattice::sweep(FluidMoments* moments) {
  const int threads = omp_get_max_threads();
  if (partition_threads_ != threads) partition_threads(threads);
  const bool odd = swapped_;
  const auto blocks = static_cast<Index>(block_rows_.size());
  const Index nx = grid_.nx(), rows = grid_.ny() * grid_.nz();
  const std::size_t segment_count = segments_.size();
#pragma omp parallel num_threads(threads) if (fluid_node_count() > kParallelThreshold)
  {
    const auto t = static_cast<std::size_t>(omp_get_thread_num());
    const std::size_t first = omp_in_parallel() ? thread_begin_[t] : 0;
    const std::size_t last = omp_in_parallel() ? thread_begin_[t + 1] : segment_count;
    if (moments == nullptr) {
      step_segments(first, last, odd);
    } else {
      // This thread's blocks run from the block of its first segment to the block of the next
      // thread's first (disjoint and covering over the threads, for any partition); its rows
      // are those that no other thread's segment touches. Whatever it cannot sum while its
      // sweep runs is summed after the barrier. Each block is summed once, by block_moments(),
      // whichever thread does it: the same bits as fluid_moments().
      const auto block_of = [&](std::size_t s) {
        return s == 0 ? Index{0} : s >= segment_count ? blocks : segments_[s].begin / FluidMoments::kBlock;
      };
      MomentsCursor cursor{block_of(first), last == 0 ? Index{0} : block_of(last),
                           first == 0 ? Index{-1} : segments_[first - 1].begin / nx,
                           last >= segment_count ? rows : segments_[last].begin / nx, !odd};
      step_segments(first, last, odd, &cursor);
#pragma omp barrier
#pragma omp for schedule(dynamic, 4)
      for (Index b = 0; b < blocks; ++b) {
        if (block_done_[static_cast<std::size_t>(b)] == 0)
          block_partial_[static_cast<std::size_t>(b)] = block_moments(b, !odd);
      }
    }
  }
  swapped_ = !swapped_;
  if (moments != nullptr) {
    FluidMoments all;  // the block sums in block order, as fluid_moments()
    for (const FluidMoments& block : block_partial_) all.add_block(block);
    *moments = all;
    moments_blocks_in_sweep_ = static_cast<Index>(std::count(block_done_.begin(), block_done_.end(), 1));
    std::fill(block_done_.begin(), block_done_.end(), 0);
  }
}

}  // namespace lbmlsm::fluid
