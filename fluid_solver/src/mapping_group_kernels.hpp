#pragma once
// Internal to MappingPath::PerNode of ShellCoupling (shell_coupling_node_groups.cpp): the
// Eq. (13) and Eq. (16) kernels of one group of K ≤ 4 links of one boundary fluid node over a
// list of 2×2×2 bricks of LSM nodes. In a header so that bench_mapping --limits times these very
// loops on cache-resident bricks against the machine's division throughput (docs/performance.md).
// Every includer must be compiled with -ffp-contract=off (see mapping_vectors.hpp).
#include <cstdint>

#include <Eigen/Core>

#include "lbmlsm/fluid/boundary_link.hpp"
#include "mapping_vectors.hpp"

namespace lbmlsm::fluid::mapping {

/// Eq. (13) for the K links at `link` (one fluid node's, consecutive) over the ascending list
/// `list` of blocks (their union or near list): Σ 1/d² and the weighted velocity of each link,
/// lanes by slot mod 8 in ascending block order, combined in a fixed order (as
/// ShellCoupling::wall_velocities_fast()). Writes to `live` the blocks of `list` with a node
/// within D of one of the K links (ascending; Eq. (16) of this step visits them) and returns
/// their number; with `near` (Near), also those within d2near = (D + kNearMargin)², their
/// number in near_count.
template <int K, bool Near>
std::int32_t eq13_group(BoundaryLink* link, double* weight_sum, const std::int32_t* list,
                        std::int32_t count, const double* pos, const double* vel, V8 d2max,
                        std::int32_t* live, V8 d2near, std::int32_t* near,
                        std::int32_t& near_count) {
  V8 mx[K], my[K], mz[K], s[K], sx[K], sy[K], sz[K];
  for (int l = 0; l < K; ++l) {
    mx[l] = splat8(link[l].midpoint.x());
    my[l] = splat8(link[l].midpoint.y());
    mz[l] = splat8(link[l].midpoint.z());
    s[l] = sx[l] = sy[l] = sz[l] = splat8(0.0);
  }
  std::int32_t live_count = 0, nears = 0;
  for (std::int32_t k = 0; k < count; ++k) {
    const std::size_t j = 24 * static_cast<std::size_t>(list[k]);
    const double* p = pos + j;
    const double* v = vel + j;
    const V8 px = load8(p), py = load8(p + 8), pz = load8(p + 16);
    const V8 vx = load8(v), vy = load8(v + 8), vz = load8(v + 16);
    unsigned any = 0, any_near = 0;
#pragma GCC unroll 4
    for (int l = 0; l < K; ++l) {
      // weights8() in its parts, to keep the lane mask.
      const V8 d2 = distance2_8(px - mx[l], py - my[l], pz - mz[l]);
      const unsigned within = within8(d2, d2max);
      const V8 w = reciprocals8(within, d2);  // Eq. (13)
      any |= within;
      if constexpr (Near) any_near |= within8(d2, d2near);
      s[l] += w;
      sx[l] = fma8(w, vx, sx[l]);
      sy[l] = fma8(w, vy, sy[l]);
      sz[l] = fma8(w, vz, sz[l]);
    }
    // Kept only if a lane is within the radius (no branch).
    live[live_count] = list[k];
    live_count += any != 0 ? 1 : 0;
    if constexpr (Near) {
      near[nears] = list[k];
      nears += any_near != 0 ? 1 : 0;
    }
  }
  for (int l = 0; l < K; ++l) {
    const double total = reduce(s[l]);
    weight_sum[l] = total;
    link[l].wall_velocity =
        total > 0.0
            ? Eigen::Vector3d(reduce(sx[l]) / total, reduce(sy[l]) / total, reduce(sz[l]) / total)
            : Eigen::Vector3d::Zero();
  }
  if constexpr (Near) near_count = nears;
  return live_count;
}

/// Eq. (16) for the K links at `link` over the blocks [begin, end) of their live list: each block's
/// node forces read once, the links' terms F̄_b w_jb / Σ_k w_kb (g = F̄_b / Σ_k w_kb, per link)
/// added in ascending link order, written once.
template <int K>
void eq16_group(const BoundaryLink* link, const double* gx, const double* gy, const double* gz,
                BlockSpan span, const double* pos, double* f4, V8 d2max) {
  V8 mx[K], my[K], mz[K], g0[K], g1[K], g2[K];
  for (int l = 0; l < K; ++l) {
    mx[l] = splat8(link[l].midpoint.x());
    my[l] = splat8(link[l].midpoint.y());
    mz[l] = splat8(link[l].midpoint.z());
    g0[l] = splat8(gx[l]);
    g1[l] = splat8(gy[l]);
    g2[l] = splat8(gz[l]);
  }
  for (const std::int32_t* k = span.begin; k < span.end; ++k) {
    const std::size_t j = 24 * static_cast<std::size_t>(*k);
    const double* p = pos + j;
    const V8 px = load8(p), py = load8(p + 8), pz = load8(p + 16);
    double* f = f4 + j;
    V8 f0 = load8(f), f1 = load8(f + 8), f2 = load8(f + 16);
#pragma GCC unroll 4
    for (int l = 0; l < K; ++l) {
      const V8 w = weights8(px - mx[l], py - my[l], pz - mz[l], d2max);  // Eq. (16)
      f0 = fma8(w, g0[l], f0);
      f1 = fma8(w, g1[l], f1);
      f2 = fma8(w, g2[l], f2);
    }
    store8(f, f0);
    store8(f + 8, f1);
    store8(f + 16, f2);
  }
}

}  // namespace lbmlsm::fluid::mapping
