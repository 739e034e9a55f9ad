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

/// The K sums of block b of deterministic_sums (nodes [b kSumBlock, (b + 1) kSumBlock) ∩ [0, n)).
template <std::size_t K, class Term>
std::array<double, K> block_sums(std::size_t b, std::size_t n, const Term& term) {
  std::array<double, K> acc{};
  const std::size_t end = (b + 1) * kSumBlock < n ? (b + 1) * kSumBlock : n;
  for (std::size_t i = b * kSumBlock; i < end; ++i) term(i, acc);
  return acc;
}

/// Returns K sums over i in [0, n): term(i, acc) adds node i's contributions into acc[0..K).
template <std::size_t K, class Term>
std::array<double, K> deterministic_sums(std::size_t n, const Term& term) {
  const std::size_t blocks = (n + kSumBlock - 1) / kSumBlock;
  std::vector<std::array<double, K>> partial(blocks);
#pragma omp parallel for schedule(static) if (n >= kMinParallelNodes)
  for (std::size_t b = 0; b < blocks; ++b) partial[b] = block_sums<K>(b, n, term);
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

/// Nodes per chunk of deterministic_sum_chunked (a stack buffer of doubles: L1-resident).
inline constexpr std::size_t kSumChunk = 256;
static_assert(kSumBlock % kSumChunk == 0, "a chunk never straddles two reduction blocks");

/// The same sum as deterministic_sum (the same terms added in the same order, so bit for bit the
/// same result), for terms that are cheaper to compute many at a time: fill(i0, len, out) writes
/// the terms of nodes [i0, i0 + len) (len ≤ kSumChunk) into out[0, len), typically in one
/// vectorised loop, and they are then added serially in index order.
template <class Fill>
double deterministic_sum_chunked(std::size_t n, const Fill& fill) {
  const std::size_t blocks = (n + kSumBlock - 1) / kSumBlock;
  std::vector<double> partial(blocks);
#pragma omp parallel for schedule(static) if (n >= kMinParallelNodes)
  for (std::size_t b = 0; b < blocks; ++b) {
    alignas(64) double terms[kSumChunk];
    double acc = 0.0;
    const std::size_t end = (b + 1) * kSumBlock < n ? (b + 1) * kSumBlock : n;
    for (std::size_t i0 = b * kSumBlock; i0 < end; i0 += kSumChunk) {
      const std::size_t len = end - i0 < kSumChunk ? end - i0 : kSumChunk;
      fill(i0, len, terms);
      for (std::size_t l = 0; l < len; ++l) acc += terms[l];
    }
    partial[b] = acc;
  }
  double total = 0.0;
  for (std::size_t b = 0; b < blocks; ++b) total += partial[b];
  return total;
}

}  // namespace lbmlsm::solid::detail
