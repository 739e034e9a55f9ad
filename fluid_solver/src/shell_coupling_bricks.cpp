// ShellCoupling's brick-level neighbour search (paper Sec. II C, Eqs. 13 and 16): the candidate
// LSM nodes of a ball (the Verlet-list builds of the boundary links, Eq. 13 at created fluid
// nodes) found by vector blocks ("bricks", the 2×2×2 bricks of MappingPath::Fast/PerNode)
// instead of node by node.
//
// query_candidates() reads ≈ 2× the nodes of the ball one by one, sorts them (a bitmap over
// their range) and the list builder gathers each into its block: per fluid node ≈ 800 scattered
// nodes, most of a list build (docs/performance.md). Here a cell list of the blocks' centres at
// the build positions gives the blocks whose bounding ball meets the query ball, ≈ 8× fewer
// entries, already grouped as the list builder needs them; each block's lanes are then tested
// with the expression of query_candidates() (dx = x_j − x, d² = dx² + dy² + dz², ≤ radius², no
// FMA: -ffp-contract=off), so the candidate set is bit for bit the node-level one:
// - a node within `radius` of the query point lies in a block whose centre c_b is within
//   radius + ρ_b ≤ radius + ρ_max of it (ρ_b: largest distance of the block's nodes from c_b);
//   the cells and centres are tested against radius + ρ_max + 1e-6, far above the rounding of
//   c_b, ρ_b and the distances (coordinates ~100, ulp ~1e-14);
// - the lanes are then tested exactly as query_candidates() tests nodes, and a block with no
//   lane within is dropped, so the blocks and the lanes kept are those of the node-level search.
// Blocks of MappingPath::Reference (runs of 4 in x, which may straddle rows of the shell) can
// be wide; above kMaxBrickRadius the node-level search is used (same results, its old speed).
//
// Compiled with -ffp-contract=off (fluid_solver/CMakeLists.txt), as shell_coupling_lists.cpp.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"
#include "cell_rows.hpp"
#include "mapping_vectors.hpp"

namespace lbmlsm::fluid {

namespace {

using namespace mapping;

constexpr double kInf = std::numeric_limits<double>::infinity();
// Above this bounding radius of the widest block (lattice units) the node-level search is used:
// a 2×2×2 brick of spacing ≈ 1 has ρ ≈ √3/2; a query of radius ≈ 6 through blocks of ρ ≈ 2
// reads about as many entries as the node-level one.
constexpr double kMaxBrickRadius = 2.0;
// As query_candidates(): far above the rounding of centres, radii and distances.
constexpr double kMargin = 1e-6;
// Below this many LSM nodes the set-up loops run on one thread.
constexpr std::int64_t kParallelNodes = 4096;

}  // namespace

void ShellCoupling::build_brick_list() {
  // After build_cell_list(): the block centres use its cells (a centre is a mean of its
  // nodes, so it lies in their bounding box, the cell grid's).
  const int lane_bits = lanes_ == 8 ? 3 : 2;
  const std::size_t lane_mask = lanes_ - 1;
  const auto nblocks = static_cast<std::size_t>(slots_) / lanes_;
  brick_pos_.assign(24 * nblocks, kInf);
  // Each node writes its own slot and each block its own centre (the maximum is exact): the
  // same arrays for any thread count.
  const std::int64_t n = n_;
#pragma omp parallel for schedule(static) if (n > kParallelNodes)
  for (std::int64_t j = 0; j < n; ++j) {
    const auto u = static_cast<std::size_t>(j);
    const auto slot = static_cast<std::size_t>(slot_[u]);
    double* p = brick_pos_.data() + 24 * (slot >> lane_bits) + (slot & lane_mask);
    p[0] = bx_[u], p[8] = by_[u], p[16] = bz_[u];
  }
  std::vector<double>& cx = brick_centre_[0];
  std::vector<double>& cy = brick_centre_[1];
  std::vector<double>& cz = brick_centre_[2];
  for (auto* c : {&cx, &cy, &cz}) c->assign(nblocks, kInf);
  double rho = 0.0;
  const auto blocks = static_cast<std::int64_t>(nblocks);
#pragma omp parallel for schedule(static) reduction(max : rho) if (n > kParallelNodes)
  for (std::int64_t k = 0; k < blocks; ++k) {
    const auto b = static_cast<std::size_t>(k);
    const double* p = brick_pos_.data() + 24 * b;
    double sx = 0.0, sy = 0.0, sz = 0.0;
    int count = 0;
    for (int l = 0; l < 8; ++l) {
      if (p[l] == kInf) continue;  // padding lane
      sx += p[l], sy += p[8 + l], sz += p[16 + l];
      ++count;
    }
    if (count == 0) continue;
    cx[b] = sx / count, cy[b] = sy / count, cz[b] = sz / count;
    for (int l = 0; l < 8; ++l) {
      if (p[l] == kInf) continue;
      const double dx = p[l] - cx[b], dy = p[8 + l] - cy[b], dz = p[16 + l] - cz[b];
      rho = std::max(rho, std::sqrt(dx * dx + dy * dy + dz * dz));
    }
  }
  brick_radius_ = rho;
  use_bricks_ = rho <= kMaxBrickRadius;
  if (!use_bricks_) return;
  // Counting sort of the blocks by cell, ascending block index within a cell.
  const auto cell_of = [&](std::size_t b) {
    const double c[3] = {cx[b], cy[b], cz[b]};
    std::size_t index = 0;
    for (int a = 2; a >= 0; --a) {
      const int d = cell_dims_[static_cast<std::size_t>(a)];
      const int k = std::clamp(static_cast<int>((c[a] - cell_origin_[a]) / cell_size_), 0, d - 1);
      index = index * static_cast<std::size_t>(d) + static_cast<std::size_t>(k);
    }
    return index;
  };
  const std::size_t cells = cell_start_.size() - 1;
  brick_cell_start_.assign(cells + 1, 0);
  std::size_t used = 0;
  for (std::size_t b = 0; b < nblocks; ++b)
    if (cx[b] != kInf) ++brick_cell_start_[cell_of(b) + 1], ++used;
  for (std::size_t c = 0; c < cells; ++c) brick_cell_start_[c + 1] += brick_cell_start_[c];
  brick_cell_ids_.resize(used);
  brick_cx_.resize(used), brick_cy_.resize(used), brick_cz_.resize(used);
  std::vector<I32> cursor(brick_cell_start_.begin(), brick_cell_start_.end() - 1);
  for (std::size_t b = 0; b < nblocks; ++b) {
    if (cx[b] == kInf) continue;
    const auto k = static_cast<std::size_t>(cursor[cell_of(b)]++);
    brick_cell_ids_[k] = static_cast<I32>(b);
    brick_cx_[k] = cx[b], brick_cy_[k] = cy[b], brick_cz_[k] = cz[b];
  }
}

std::size_t ShellCoupling::query_blocks(double x, double y, double z, double radius,
                                        std::vector<I32>& blocks, AlignedDoubles& pos) const {
  // The blocks holding a node within `radius` of (x, y, z) at the build positions, ascending,
  // and per block its 24 build coordinates (x, y, z of its 8 lanes) with the lanes beyond at
  // +inf: what the node-level search and the gather into blocks made (header comment). Returns
  // their number; `pos` only grows (its size is a high-water mark: a resize per query
  // zero-filled what is written next, ≈ 10 % of a list build).
  LBMLSM_ASSERT(use_bricks_);
  std::size_t found = 0;  // entries of `blocks` in use (its size only grows, as pos's)
  const double p[3] = {x, y, z};
  const double reach = radius + brick_radius_ + kMargin, reach2 = reach * reach;
  for_each_cell_run_in_ball(p, reach, cell_origin_, cell_size_, cell_dims_, [&](std::size_t first, std::size_t end) {
    const auto k0 = static_cast<std::size_t>(brick_cell_start_[first]);
    const auto k1 = static_cast<std::size_t>(brick_cell_start_[end]);
    std::size_t w_out = found;
    if (blocks.size() < w_out + (k1 - k0)) blocks.resize(2 * (w_out + (k1 - k0)));
    I32* o = blocks.data();
    for (std::size_t k = k0; k < k1; ++k) {
      const double dx = brick_cx_[k] - x, dy = brick_cy_[k] - y, dz = brick_cz_[k] - z;
      o[w_out] = brick_cell_ids_[k];  // kept only if within (no branch)
      w_out += dx * dx + dy * dy + dz * dz <= reach2 ? 1 : 0;
    }
    found = w_out;
  });
  sort_candidates(blocks.data(), found);
  // The lanes within radius, tested as query_candidates() tests a node.
  const double r2 = radius * radius;
  const V8 xv = splat8(x), yv = splat8(y), zv = splat8(z), r2v = splat8(r2), inf = splat8(kInf);
  if (pos.size() < 24 * found) pos.resize(2 * 24 * found);
  std::size_t kept = 0;
  for (std::size_t k = 0; k < found; ++k) {
    const I32 block = blocks[k];
    const double* b = brick_pos_.data() + 24 * static_cast<std::size_t>(block);
    const V8 bx = load8(b), by = load8(b + 8), bz = load8(b + 16);
    const V8 dx = bx - xv, dy = by - yv, dz = bz - zv;
    const V8 d2 = dx * dx + dy * dy + dz * dz;  // no FMA (-ffp-contract=off), as the scalar test
    const auto in = reinterpret_cast<M8>(d2 <= r2v);  // all ones where within
    double* out = pos.data() + 24 * kept;
    store8(out, reinterpret_cast<V8>((reinterpret_cast<M8>(bx) & in) |
                                     (reinterpret_cast<M8>(inf) & ~in)));
    store8(out + 8, reinterpret_cast<V8>((reinterpret_cast<M8>(by) & in) |
                                         (reinterpret_cast<M8>(inf) & ~in)));
    store8(out + 16, reinterpret_cast<V8>((reinterpret_cast<M8>(bz) & in) |
                                          (reinterpret_cast<M8>(inf) & ~in)));
    blocks[kept] = block;  // kept only if a lane is within (no branch)
    kept += within8(d2, r2v) != 0 ? 1 : 0;
  }
  return kept;
}

}  // namespace lbmlsm::fluid
