// bench_mapping --limits: what this machine allows the Eq. (13)/(16) kernels of
// MappingPath::PerNode, measured in the same run as the real passes (mapping_limits.hpp).
//
// Compiled with -ffp-contract=off, as the kernels' own translation unit (bench/fluid/CMakeLists.txt).
#include "mapping_limits.hpp"

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"
#include "mapping_group_kernels.hpp"
#include "mapping_vectors.hpp"

namespace lbmlsm::fluid::bench {

namespace {

using namespace mapping;

double thread_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

/// Bricks of 8 LSM nodes (x, y, z, then velocities and forces alike, as ShellCoupling's blocked
/// arrays) spread uniformly over a cube of edge a about the origin, where the links' midpoints
/// sit: a = (4π D³/3 / 0.47)^(1/3), so that ≈ 47 % of the lanes are within D, as at paper scale.
struct Bricks {
  std::vector<double, detail::CacheLineAllocator<double>> pos, vel, force;
  std::vector<std::int32_t> list, live, near;
  explicit Bricks(int count, double cutoff) {
    const auto n = static_cast<std::size_t>(count);
    pos.resize(24 * n);
    vel.resize(24 * n);
    force.assign(24 * n, 0.0);
    list.resize(n);
    live.resize(n);
    near.resize(n);
    const double edge = std::cbrt(4.0 * M_PI * cutoff * cutoff * cutoff / 3.0 / 0.47);
    std::uint64_t state = 0x9e3779b97f4a7c15ULL;
    const auto uniform = [&state] {  // splitmix64 → [0, 1)
      std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
      z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
      z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
      return static_cast<double>((z ^ (z >> 31)) >> 11) * 0x1.0p-53;
    };
    for (std::size_t k = 0; k < 24 * n; ++k) {
      pos[k] = edge * (uniform() - 0.5);
      vel[k] = 1e-3 * (uniform() - 0.5);
    }
    for (std::size_t k = 0; k < n; ++k) list[k] = static_cast<std::int32_t>(k);
  }
};

/// One kernel's cost in ns per (link, block) evaluation: the best of 5 repetitions, each
/// sweeping `bricks` about `evaluations` / K times.
template <int K>
std::array<double, 2> time_group(Bricks& b, double cutoff, std::int64_t evaluations) {
  std::array<BoundaryLink, K> link{};
  // Midpoints r + e_i/2 of one fluid node r at the origin.
  for (int l = 0; l < K; ++l)
    link[static_cast<std::size_t>(l)].midpoint =
        Eigen::Vector3d(l == 0 ? 0.5 : 0.0, l == 1 ? 0.5 : 0.0, l == 2 ? 0.5 : (l == 3 ? -0.5 : 0.0));
  std::array<double, K> weight_sum{}, gx{}, gy{}, gz{};
  gx.fill(1e-12), gy.fill(1e-12), gz.fill(1e-12);
  const V8 d2max = splat8(cutoff * cutoff), d2near = splat8((cutoff + 0.1) * (cutoff + 0.1));
  const auto count = static_cast<std::int32_t>(b.list.size());
  const std::int64_t sweeps = std::max<std::int64_t>(1, evaluations / (K * count));
  double best13 = 1e300, best16 = 1e300;
  std::int32_t near_count = 0, live = 0;
  for (int rep = 0; rep < 5; ++rep) {
    double t0 = thread_seconds();
    for (std::int64_t s = 0; s < sweeps; ++s)
      live += eq13_group<K, false>(link.data(), weight_sum.data(), b.list.data(), count,
                                   b.pos.data(), b.vel.data(), d2max, b.live.data(), d2near,
                                   b.near.data(), near_count);
    best13 = std::min(best13, thread_seconds() - t0);
    const BlockSpan span{b.list.data(), b.list.data() + count};
    t0 = thread_seconds();
    for (std::int64_t s = 0; s < sweeps; ++s)
      eq16_group<K>(link.data(), gx.data(), gy.data(), gz.data(), span, b.pos.data(),
                    b.force.data(), d2max);
    best16 = std::min(best16, thread_seconds() - t0);
  }
  LBMLSM_CHECK(live > 0 && weight_sum[0] > 0.0, "bench_mapping --limits: no lane within D");
  const double per = 1e9 / static_cast<double>(sweeps * K * count);
  return {best13 * per, best16 * per};
}

/// ns per 8-lane IEEE division (reciprocals8, the one each evaluation issues): 16 independent
/// divisions per iteration, each summed so that none is dead.
double time_division(std::int64_t divisions) {
  V8 d[16], s[16];
  for (int i = 0; i < 16; ++i) {
    d[i] = splat8(3.0 + i);
    s[i] = splat8(0.0);
  }
  const std::int64_t iterations = std::max<std::int64_t>(1, divisions / 16);
  double best = 1e300;
  for (int rep = 0; rep < 5; ++rep) {
    const double t0 = thread_seconds();
    for (std::int64_t n = 0; n < iterations; ++n) {
#pragma GCC unroll 16
      for (int i = 0; i < 16; ++i) s[i] += reciprocals8(0xffu, d[i]);
      // The divisors are opaque to the compiler, so that no division is hoisted out of the loop.
      __asm__ volatile("" : "+v"(d[0]), "+v"(d[1]), "+v"(d[2]), "+v"(d[3]), "+v"(d[4]),
                       "+v"(d[5]), "+v"(d[6]), "+v"(d[7]));
      __asm__ volatile("" : "+v"(d[8]), "+v"(d[9]), "+v"(d[10]), "+v"(d[11]), "+v"(d[12]),
                       "+v"(d[13]), "+v"(d[14]), "+v"(d[15]));
    }
    best = std::min(best, thread_seconds() - t0);
  }
  double sum = 0.0;
  for (int i = 0; i < 16; ++i) sum += reduce(s[i]);
  LBMLSM_CHECK(sum > 0.0, "bench_mapping --limits: division sums vanished");
  return 1e9 * best / static_cast<double>(16 * iterations);
}

}  // namespace

MappingLimits measure_mapping_limits(const std::vector<BoundaryLink>& links, double cutoff) {
  MappingLimits m;
  // The scene's links by group size K (each fluid node's n links in ⌈n/4⌉ groups of nearly
  // equal size, as ShellCoupling::build_groups()).
  std::array<double, 5> links_with{};
  for (std::size_t a = 0, b = 0; a < links.size(); a = b) {
    b = a + 1;
    while (b < links.size() && links[b].node == links[a].node) ++b;
    const std::size_t n = b - a, c = (n + 3) / 4;
    for (std::size_t k = 0; k < c; ++k) {
      const std::size_t size = n * (k + 1) / c - n * k / c;
      links_with[size] += static_cast<double>(size);
    }
  }
  double total = 0.0;
  for (int k = 1; k <= 4; ++k) total += links_with[static_cast<std::size_t>(k)];
  LBMLSM_CHECK(total > 0.0, "bench_mapping --limits: no boundary links");
  for (int k = 1; k <= 4; ++k) m.share[k - 1] = links_with[static_cast<std::size_t>(k)] / total;

  const std::int64_t evaluations = 20'000'000;  // per kernel and repetition: ≈ 30 ms
  for (const int bricks : {64, 16384}) {
    Bricks b(bricks, cutoff);
    const bool l1 = bricks == 64;
    const std::array<std::array<double, 2>, 4> r{
        time_group<1>(b, cutoff, evaluations), time_group<2>(b, cutoff, evaluations),
        time_group<3>(b, cutoff, evaluations), time_group<4>(b, cutoff, evaluations)};
    for (std::size_t k = 0; k < 4; ++k) {
      (l1 ? m.eq13_l1 : m.eq13_l3)[k] = r[k][0];
      (l1 ? m.eq16_l1 : m.eq16_l3)[k] = r[k][1];
    }
  }
  m.division = time_division(evaluations);
  return m;
}

double MappingLimits::mix(const std::array<double, 4>& per_k) const {
  double s = 0.0;
  for (std::size_t k = 0; k < 4; ++k) s += share[k] * per_k[k];
  return s;
}

void print_mapping_limits(const MappingLimits& m, double evaluated13, double evaluated16,
                          double cpu13_ms, double cpu16_ms, double wall13_ms, double wall16_ms,
                          int threads) {
  std::printf("\nlimits of the Eq. (13)/(16) kernels on this machine (one thread, this run):\n");
  std::printf("  links in groups of K = 1, 2, 3, 4: %.1f, %.1f, %.1f, %.1f %%\n", 100 * m.share[0],
              100 * m.share[1], 100 * m.share[2], 100 * m.share[3]);
  std::printf("  %-44s %8s %8s %8s %8s %8s\n", "ns per (link, block) evaluation", "K=1", "K=2",
              "K=3", "K=4", "mix");
  const auto row = [&m](const char* name, const std::array<double, 4>& v) {
    std::printf("  %-44s %8.3f %8.3f %8.3f %8.3f %8.3f\n", name, v[0], v[1], v[2], v[3], m.mix(v));
  };
  row("Eq. 13 kernel, bricks in L1 (64 bricks)", m.eq13_l1);
  row("Eq. 13 kernel, bricks streamed (16384, 6 MB)", m.eq13_l3);
  row("Eq. 16 kernel, bricks in L1", m.eq16_l1);
  row("Eq. 16 kernel, bricks streamed", m.eq16_l3);
  std::printf("  8-lane IEEE division (one per evaluation): %.3f ns\n", m.division);
  const double real13 = 1e6 * cpu13_ms / evaluated13, real16 = 1e6 * cpu16_ms / evaluated16;
  std::printf("  the real passes (CPU time / evaluations): Eq. 13 %.3f ns, Eq. 16 %.3f ns\n", real13,
              real16);
  const double t = std::max(1, threads);
  const double division_ms = 1e-6 * (evaluated13 + evaluated16) * m.division / t;
  const double core_ms = 1e-6 * (evaluated13 * m.mix(m.eq13_l1) + evaluated16 * m.mix(m.eq16_l1)) / t;
  const double measured_ms = wall13_ms + wall16_ms;
  std::printf("Eqs. (13)+(16) per step on %d threads: measured %.2f ms wall; at the kernels' L1 "
              "speed %.2f ms; the divisions alone %.2f ms\n",
              threads, measured_ms, core_ms, division_ms);
  std::printf("mapping: %.2f ms per step; limit %.2f ms; ratio %.2f\n", measured_ms, division_ms,
              measured_ms / division_ms);
}

}  // namespace lbmlsm::fluid::bench
