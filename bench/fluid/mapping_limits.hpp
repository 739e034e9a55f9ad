#pragma once
// bench_mapping --limits: what this machine allows the Eq. (13)/(16) kernels of
// MappingPath::PerNode (mapping_group_kernels.hpp), measured in the same run as the real passes.
//
// Each (link, block) evaluation issues one 8-lane IEEE division (1/d², Eqs. 13 and 16) and
// ≈ 11 other vector operations. Timed here on one thread:
// - the kernels themselves (the very templates the fluid runs) over synthetic bricks that sit in
//   L1 (64 bricks, 24 kB: no memory cost, the in-core speed) and that stream from L3 (16 384
//   bricks, 6 MB), for K = 1 … 4 links per group, and their mix weighted by the scene's links;
// - the throughput of that division alone (16 independent divisions per iteration), the floor
//   of any evaluation that computes 1/d² exactly, as the bits of the results require.
// The limit of a pass is then (evaluations) × (ns per division) / (threads), next to the
// measured pass.
#include <array>
#include <vector>

#include "lbmlsm/fluid/boundary_link.hpp"

namespace lbmlsm::fluid::bench {

struct MappingLimits {
  std::array<double, 4> share{};  ///< fraction of the links in groups of K = 1 … 4
  std::array<double, 4> eq13_l1{}, eq13_l3{}, eq16_l1{}, eq16_l3{};  ///< ns per evaluation
  double division = 0.0;  ///< ns per 8-lane IEEE division
  /// The per-K costs weighted by the links' shares.
  double mix(const std::array<double, 4>& per_k) const;
};

/// Times the kernels and the division on the calling thread (≈ 1–2 s).
MappingLimits measure_mapping_limits(const std::vector<BoundaryLink>& links, double cutoff);

/// Prints the table and the last line `mapping: <ms> ms per step; limit <ms> ms; ratio <x>`
/// for passes of `evaluated13` / `evaluated16` (link, block) evaluations that took the given
/// median CPU and wall milliseconds on `threads` threads.
void print_mapping_limits(const MappingLimits& m, double evaluated13, double evaluated16,
                          double cpu13_ms, double cpu16_ms, double wall13_ms, double wall16_ms,
                          int threads);

}  // namespace lbmlsm::fluid::bench
