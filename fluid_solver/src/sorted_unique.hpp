#pragma once
// Internal to the fluid solver: the ascending distinct values of a list of lattice node indices
// (what std::sort + std::unique make), by a byte per node when the list is long.
//
// A geometry change of the impact scene touches ≈ 6 000 nodes at once (the lattice-aligned
// shell's pole crossing a lattice plane), i.e. ≈ 1.2e5 node indices with their neighbours:
// their sort took ≈ 8 ms (perf, bench_classify --velocity), a pass over one byte per node of
// the 1.7e6-node box ≈ 0.2 ms.
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

namespace lbmlsm::fluid::detail {

/// Sorts `v` (values in [0, size)) ascending and drops repeats. `marks` is scratch: all zero
/// between calls (resized to `size` when needed).
template <typename I>
void sort_unique_nodes(std::vector<I>& v, I size, std::vector<std::uint8_t>& marks) {
  const auto n = static_cast<std::size_t>(size);
  if (v.size() < 64 || v.size() < n / 256) {  // short: a sort is cheaper than the pass
    std::sort(v.begin(), v.end());
    v.erase(std::unique(v.begin(), v.end()), v.end());
    return;
  }
  if (marks.size() < n) marks.assign(n, 0);
  I lo = size, hi = 0;
  for (const I x : v) {
    marks[static_cast<std::size_t>(x)] = 1;
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  std::size_t w = 0;
  auto k = static_cast<std::size_t>(lo);
  const auto end = static_cast<std::size_t>(hi) + 1;
  const std::uint8_t* m = marks.data();
  while (k < end) {
    if (k + 8 <= end) {  // eight unmarked nodes at a time
      std::uint64_t word;
      std::memcpy(&word, m + k, 8);
      if (word == 0) {
        k += 8;
        continue;
      }
    }
    if (m[k] != 0) {
      v[w++] = static_cast<I>(k);
      marks[k] = 0;
    }
    ++k;
  }
  v.resize(w);
}

}  // namespace lbmlsm::fluid::detail
