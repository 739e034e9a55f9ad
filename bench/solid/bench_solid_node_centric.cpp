// bench_solid_node_centric: a prototype force kernel for issue 9, timed against the library's
// plane-sweep kernel (SpringNetwork::compute_spring_forces) on the paper's shell (R = 50, h = 10).
//
// Prototype, not the library's kernel: each node sums Eq. (9) over its own 18 {100}/{110} springs
// (every spring evaluated from both ends), with no gathers: the nodes are cut into sub-ranges of
// consecutive indices over which every slot's neighbour offset j − i is constant (≈ the rows of
// the shell), so a slot's neighbour positions are one plain vector load per 8 nodes; absent bonds
// are masked by each node's 18 presence bits. The sums stay in registers and are stored once per
// node (no read-modify-write of sums in memory, no carry between planes). Explicit AVX-512
// (GCC 12 compiles the same fixed 8-lane loop to two masked 256-bit halves at 2.7x the time,
// docs/performance.md). The summation order is not the sweep's, so forces agree to round-off
// only; the result line reports max |ΔF| / max |F| against the library kernel.
//
// CPU time of the calling thread, 1 thread, best of the repetitions, kernels alternated.
#include <omp.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "lbmlsm/solid/spring_network.hpp"

#if defined(__AVX512F__) && defined(__AVX512VL__)
#include <immintrin.h>
#define LBMLSM_HAVE_AVX512 1
#endif

namespace {

using lbmlsm::solid::NodeArrays;
using lbmlsm::solid::SpringNetwork;

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

constexpr int kSlots = SpringNetwork::kSlots;
constexpr int kAbsent = 1 << 30;

// Consecutive nodes [begin, begin + length) with one neighbour offset per slot (kAbsent: no node
// of the sub-range has that bond).
struct SubRange {
  int begin = 0, length = 0;
  int offset[kSlots];
};

std::vector<SubRange> sub_ranges(const SpringNetwork& net, std::vector<unsigned>& presence) {
  const int n = static_cast<int>(net.node_count());
  presence.assign(static_cast<std::size_t>(n) + 8, 0u);  // + 8: masked loads never need it
  std::vector<SubRange> subs;
  for (int i = 0; i < n; ++i) {
    unsigned p = 0;
    for (int s = 0; s < kSlots; ++s) p |= (net.neighbour(i, s) != i ? 1u : 0u) << s;
    presence[static_cast<std::size_t>(i)] = p;
    bool extends = !subs.empty();
    for (int s = 0; s < kSlots && extends; ++s) {
      const int o = subs.back().offset[s];
      extends = !((p >> s) & 1u) || o == kAbsent || o == net.neighbour(i, s) - i;
    }
    if (!extends) {
      SubRange r;
      r.begin = i;
      std::fill(r.offset, r.offset + kSlots, kAbsent);
      subs.push_back(r);
    }
    SubRange& r = subs.back();
    ++r.length;
    for (int s = 0; s < kSlots; ++s) {
      if ((p >> s) & 1u) r.offset[s] = net.neighbour(i, s) - i;
    }
  }
  return subs;
}

#ifdef LBMLSM_HAVE_AVX512
// Eq. (9) per node: F_i = Σ_s k (1 − r0_s/|d|) d, d = r_j − r_i, 8 nodes per vector.
void node_centric_forces(const std::vector<SubRange>& subs, const unsigned* presence, double k,
                         const NodeArrays& x, NodeArrays& f) {
  const double *px = x.x.data(), *py = x.y.data(), *pz = x.z.data();
  double *fx = f.x.data(), *fy = f.y.data(), *fz = f.z.data();
  const __m512d one = _mm512_set1_pd(1.0), tiny = _mm512_set1_pd(1.0e-300),
                kk = _mm512_set1_pd(k);
  for (const SubRange& r : subs) {
    for (int c0 = 0; c0 < r.length; c0 += 8) {
      const int m = r.begin + c0, left = r.length - c0;
      const __mmask8 valid = left >= 8 ? __mmask8(0xff) : static_cast<__mmask8>((1u << left) - 1);
      const __m512d xm = _mm512_maskz_loadu_pd(valid, px + m);
      const __m512d ym = _mm512_maskz_loadu_pd(valid, py + m);
      const __m512d zm = _mm512_maskz_loadu_pd(valid, pz + m);
      const __m256i bits = _mm256_maskz_loadu_epi32(valid, presence + m);
      __m512d sx = _mm512_setzero_pd(), sy = sx, sz = sx;
      for (int s = 0; s < kSlots; ++s) {
        const int o = r.offset[s];
        if (o == kAbsent) continue;
        const __mmask8 p = _mm256_test_epi32_mask(bits, _mm256_set1_epi32(1 << s));
        const __m512d dx = _mm512_sub_pd(_mm512_mask_loadu_pd(xm, p, px + m + o), xm);
        const __m512d dy = _mm512_sub_pd(_mm512_mask_loadu_pd(ym, p, py + m + o), ym);
        const __m512d dz = _mm512_sub_pd(_mm512_mask_loadu_pd(zm, p, pz + m + o), zm);
        const __m512d r2 = _mm512_add_pd(
            _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dy, dy, _mm512_mul_pd(dx, dx))), tiny);
        const double r0 = s < SpringNetwork::kNearestSlots ? 1.0 : std::numbers::sqrt2;
        const __m512d c = _mm512_maskz_mul_pd(
            p, kk, _mm512_sub_pd(one, _mm512_div_pd(_mm512_set1_pd(r0), _mm512_sqrt_pd(r2))));
        sx = _mm512_fmadd_pd(c, dx, sx);
        sy = _mm512_fmadd_pd(c, dy, sy);
        sz = _mm512_fmadd_pd(c, dz, sz);
      }
      _mm512_mask_storeu_pd(fx + m, valid, sx);
      _mm512_mask_storeu_pd(fy + m, valid, sy);
      _mm512_mask_storeu_pd(fz + m, valid, sz);
    }
  }
}
#endif

}  // namespace

int main(int argc, char** argv) {
  try {
    int repetitions = 9;
    for (int i = 1; i < argc; ++i) {
      const std::string arg = argv[i];
      if (arg == "--help" || arg == "-h") {
        std::printf("usage: bench_solid_node_centric [--repetitions N]\n\n"
                    "Times a prototype gather-free node-centric spring-force kernel against the\nlibrary's plane sweep on the paper's shell (R = 50, h = 10), 1 thread, CPU time,\nalternating (docs/performance.md, \"Solid kernel: where the time goes\").\n"
                    "  --repetitions N  timed repetitions per variant (default 9)\n");
        return 0;
      }
      LBMLSM_CHECK(arg == "--repetitions" && i + 1 < argc,
                   "usage: bench_solid_node_centric [--repetitions N]  (got '" << arg << "')");
      repetitions = std::atoi(argv[++i]);
      LBMLSM_CHECK(repetitions >= 1, "--repetitions " << argv[i] << " must be >= 1");
    }
#ifndef LBMLSM_HAVE_AVX512
    std::fprintf(stderr, "bench_solid_node_centric: built without AVX-512; nothing to time\n");
    return 1;
#else
    omp_set_num_threads(1);
    const SpringNetwork net(lbmlsm::solid::spherical_shell_sites(50.0, 10.0),
                            Eigen::Vector3d::Zero(), 67.5, 11.25);
    LBMLSM_CHECK(net.stiffness_scales().empty(), "prototype: uniform springs only");
    std::vector<unsigned> presence;
    const std::vector<SubRange> subs = sub_ranges(net, presence);
    std::size_t lanes = 0;
    for (const SubRange& r : subs) lanes += static_cast<std::size_t>((r.length + 7) / 8 * 8);
    std::printf("shell R=50 h=10: %zu nodes, %zu springs; %zu sub-ranges (%.2f nodes each), "
                "lane use %.3f\n",
                net.node_count(), net.bond_count(), subs.size(),
                static_cast<double>(net.node_count()) / static_cast<double>(subs.size()),
                static_cast<double>(net.node_count()) / static_cast<double>(lanes));
    NodeArrays x = net.reference_positions(), f_sweep, f_node;
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> noise(-0.05, 0.05);
    for (std::size_t i = 0; i < x.size(); ++i) {
      x.x[i] += noise(rng), x.y[i] += noise(rng), x.z[i] += noise(rng);
    }
    f_node.resize(net.node_count());
    const auto best_of = [&](auto&& kernel) {
      double best = 1e300;
      for (int rep = 0; rep <= repetitions; ++rep) {  // rep 0: warm-up
        const double t0 = thread_cpu_seconds();
        for (int it = 0; it < 5; ++it) kernel();
        if (rep > 0) best = std::min(best, (thread_cpu_seconds() - t0) / 5.0);
      }
      return best;
    };
    for (int round = 0; round < 2; ++round) {  // alternated: sweep, prototype, sweep, prototype
      const double sweep = best_of([&] { net.compute_spring_forces(x, f_sweep); });
      const double node = best_of(
          [&] { node_centric_forces(subs, presence.data(), net.spring_constant(), x, f_node); });
      double diff = 0.0, scale = 0.0;
      for (std::size_t i = 0; i < x.size(); ++i) {
        diff = std::max({diff, std::abs(f_node.x[i] - f_sweep.x[i]),
                         std::abs(f_node.y[i] - f_sweep.y[i]), std::abs(f_node.z[i] - f_sweep.z[i])});
        scale = std::max({scale, std::abs(f_sweep.x[i]), std::abs(f_sweep.y[i]),
                          std::abs(f_sweep.z[i])});
      }
      std::printf("forces, 1 thread: plane sweep %.3f ms CPU, node-centric prototype %.3f ms CPU "
                  "(ratio %.2f); max |dF| / max |F| = %.2e\n",
                  1e3 * sweep, 1e3 * node, node / sweep, diff / scale);
    }
    return 0;
#endif
  } catch (const lbmlsm::Error& e) {
    std::fprintf(stderr, "bench_solid_node_centric: %s\n", e.what());
    return 1;
  }
}
