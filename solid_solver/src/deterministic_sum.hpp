#pragma once
/// @file deterministic_sum.hpp
/// Private helper: OpenMP reductions whose result does not depend on the thread count.
///
/// `#pragma omp parallel for reduction(+:s)` adds per-thread partial sums whose boundaries move
/// with the thread count, so the rounding (and hence the last bits of an energy or a Lanczos
/// coefficient) would change between a 1-thread and a 2-thread run. Here the index range is cut
/// into fixed blocks of kSumBlock nodes (independent of the thread count); each block is summed
/// serially in index order, and the block sums are then combined serially in block order. The
/// result is bit-for-bit identical for any number of threads.
#include <array>
#include <cstddef>
#include <vector>

#include "lbmlsm/solid/spring_network.hpp"

namespace lbmlsm::solid::detail {

/// Nodes per reduction block (fixed, so the summation order is fixed).
inline constexpr std::size_t kSumBlock = 2048;
/// Below this many nodes, per-node loops run on one thread (see SpringNetwork::kMinParallelNodes).
inline constexpr std::size_t kMinParallelNodes = SpringNetwork::kMinParallelNodes;

/// Returns K sums over i in [0, n): term(i, acc) adds node i's contributions into acc[0..K).
template <std::size_t K, class Term>
std::array<double, K> deterministic_sums(std::size_t n, const Term& term) {
  const std::size_t blocks = (n + kSumBlock - 1) / kSumBlock;
  std::vector<std::array<double, K>> partial(blocks);
#pragma omp parallel for schedule(static) if (n >= kMinParallelNodes)
  for (std::size_t b = 0; b < blocks; ++b) {
    std::array<double, K> acc{};
    const std::size_t end = (b + 1) * kSumBlock < n ? (b + 1) * kSumBlock : n;
    for (std::size_t i = b * kSumBlock; i < end; ++i) term(i, acc);
    partial[b] = acc;
  }
  std::array<double, K> total{};
  for (std::size_t b = 0; b < blocks; ++b) {
    for (std::size_t c = 0; c < K; ++c) total[c] += partial[b][c];
  }
  return total;
}

/// Single sum over i in [0, n) of term(i) (a double), thread-count independent.
template <class Term>
double deterministic_sum(std::size_t n, const Term& term) {
  return deterministic_sums<1>(
      n, [&](std::size_t i, std::array<double, 1>& acc) { acc[0] += term(i); })[0];
}

}  // namespace lbmlsm::solid::detail
