// ShellCoupling::scan_positions(): the per-step pass over the caller's interface positions (the
// NaN/Inf test, the Verlet displacement and the √3/2 coverage test of Sec. II C), in AVX-512
// registers where available, with the same operations per node as the scalar loop (which stays
// for the remainder of each thread's range and for builds without AVX-512).
// Compiled with -ffp-contract=off (fluid_solver/CMakeLists.txt), like shell_coupling.cpp: the
// squared distances must round alike in both paths.
#include <omp.h>
#if defined(__AVX512F__) && defined(__AVX512DQ__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <cmath>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"

namespace lbmlsm::fluid {

namespace {

// Below this size the pass runs on one thread (OpenMP start-up would dominate).
constexpr std::int64_t kParallelNodes = 4096;
// (√3/2)²: an LBM node at most this squared distance from an LSM node is SOLID (Sec. II C).
constexpr double kCover2 = 0.75;

/// The box as the scan sees it: origin and sizes (doubles: the cell arithmetic is exact on small
/// integers).
struct ScanBox {
  double ox, oy, oz, nx, ny, nz;
};

/// One LSM node at (x, y, z), built (Verlet list) at (qx, qy, qz): its coverage key (cell of the
/// lower corner in the box grown by one node per side, << 8, | the mask of the 8 corners within
/// √3/2 and inside the box; 0 if none), whether a coordinate is not finite, and |x − q|².
inline std::uint64_t scan_node(double x, double y, double z, double qx, double qy, double qz,
                               const ScanBox& g, bool& bad, double& e2) {
  // x − x is 0 for a finite x and NaN for NaN or ±inf.
  bad = !((x - x == 0.0) & (y - y == 0.0) & (z - z == 0.0));
  // Verlet criterion: displacement since the last list build.
  const double ex = x - qx, ey = y - qy, ez = z - qz;
  e2 = ex * ex + ey * ey + ez * ez;
  // The lattice nodes within √3/2 of a point p are among the 8 corners of the unit cell that
  // contains p: per axis, |x − p| ≤ √3/2 < 1 allows only floor(p) and floor(p) + 1.
  const double X = x - g.ox, Y = y - g.oy, Z = z - g.oz;
  const double fx = std::floor(X), fy = std::floor(Y), fz = std::floor(Z);
  const bool inside = (fx >= -1.0) & (fx <= g.nx) & (fy >= -1.0) & (fy <= g.ny) & (fz >= -1.0) &
                      (fz <= g.nz);  // some corner in the box
  const double ax0 = X - fx, ax1 = X - (fx + 1.0), ay0 = Y - fy, ay1 = Y - (fy + 1.0);
  const double az0 = Z - fz, az1 = Z - (fz + 1.0);
  const double sx0 = ax0 * ax0, sx1 = ax1 * ax1, sy0 = ay0 * ay0, sy1 = ay1 * ay1;
  const double sz0 = az0 * az0, sz1 = az1 * az1;
  // Corners inside the box, per axis and side.
  const bool x0 = (fx >= 0.0) & (fx <= g.nx - 1.0), x1 = (fx >= -1.0) & (fx <= g.nx - 2.0);
  const bool y0 = (fy >= 0.0) & (fy <= g.ny - 1.0), y1 = (fy >= -1.0) & (fy <= g.ny - 2.0);
  const bool z0 = (fz >= 0.0) & (fz <= g.nz - 1.0), z1 = (fz >= -1.0) & (fz <= g.nz - 2.0);
  // d² = dx² + dy² + dz², summed in that order, as the coverage has always been tested.
  const std::uint64_t mask =
      static_cast<std::uint64_t>(x0 & y0 & z0 & (sx0 + sy0 + sz0 <= kCover2)) |
      static_cast<std::uint64_t>(x1 & y0 & z0 & (sx1 + sy0 + sz0 <= kCover2)) << 1 |
      static_cast<std::uint64_t>(x0 & y1 & z0 & (sx0 + sy1 + sz0 <= kCover2)) << 2 |
      static_cast<std::uint64_t>(x1 & y1 & z0 & (sx1 + sy1 + sz0 <= kCover2)) << 3 |
      static_cast<std::uint64_t>(x0 & y0 & z1 & (sx0 + sy0 + sz1 <= kCover2)) << 4 |
      static_cast<std::uint64_t>(x1 & y0 & z1 & (sx1 + sy0 + sz1 <= kCover2)) << 5 |
      static_cast<std::uint64_t>(x0 & y1 & z1 & (sx0 + sy1 + sz1 <= kCover2)) << 6 |
      static_cast<std::uint64_t>(x1 & y1 & z1 & (sx1 + sy1 + sz1 <= kCover2)) << 7;
  // Linear index of the cell's lower corner in the box grown by one node per side (exact:
  // small integers in double).
  const double cell =
      inside ? (fx + 1.0) + (g.nx + 2.0) * ((fy + 1.0) + (g.ny + 2.0) * (fz + 1.0)) : 0.0;
  const auto c = static_cast<std::uint64_t>(static_cast<std::int64_t>(cell));
  return inside && mask != 0 ? (c << 8) | mask : 0;
}

#if defined(__AVX512F__) && defined(__AVX512DQ__)
/// x, y, z of 8 nodes from 24 packed coordinates (x0 y0 z0 x1 …).
inline void load_xyz(const double* p, __m512d& x, __m512d& y, __m512d& z) {
  const __m512d a0 = _mm512_loadu_pd(p), a1 = _mm512_loadu_pd(p + 8), a2 = _mm512_loadu_pd(p + 16);
  // permutex2var indices: 0–7 the first operand, 8–15 the second.
  const __m512i ix0 = _mm512_setr_epi64(0, 3, 6, 9, 12, 15, 0, 0);
  const __m512i ix1 = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 10, 13);
  const __m512i iy0 = _mm512_setr_epi64(1, 4, 7, 10, 13, 0, 0, 0);
  const __m512i iy1 = _mm512_setr_epi64(0, 1, 2, 3, 4, 8, 11, 14);
  const __m512i iz0 = _mm512_setr_epi64(2, 5, 8, 11, 14, 0, 0, 0);
  const __m512i iz1 = _mm512_setr_epi64(0, 1, 2, 3, 4, 9, 12, 15);
  x = _mm512_permutex2var_pd(_mm512_permutex2var_pd(a0, ix0, a1), ix1, a2);
  y = _mm512_permutex2var_pd(_mm512_permutex2var_pd(a0, iy0, a1), iy1, a2);
  z = _mm512_permutex2var_pd(_mm512_permutex2var_pd(a0, iz0, a1), iz1, a2);
}

/// scan_node() for 8 nodes at once: the same operations on each lane, so the same keys, bad
/// flags and e2 (IEEE arithmetic is lane-wise; floor is roundscale toward −∞; a comparison
/// with NaN is false, as in C++). Adds the bad nodes to `bad` and e2 > m ? e2 : m to the lanes
/// of `max_d2`; returns the keys.
inline __m512i scan8(const double* p, const double* q, const ScanBox& g, std::int64_t& bad,
                     __m512d& max_d2) {
  __m512d x, y, z, qx, qy, qz;
  load_xyz(p, x, y, z);
  load_xyz(q, qx, qy, qz);
  constexpr int kNonFinite = 0x01 | 0x08 | 0x10 | 0x80;  // QNaN | +Inf | −Inf | SNaN
  const __mmask8 nonfinite = static_cast<__mmask8>(
      _mm512_fpclass_pd_mask(x, kNonFinite) | _mm512_fpclass_pd_mask(y, kNonFinite) |
      _mm512_fpclass_pd_mask(z, kNonFinite));
  bad += __builtin_popcount(static_cast<unsigned>(nonfinite));
  const auto sub = [](__m512d a, __m512d b) { return _mm512_sub_pd(a, b); };
  const auto add = [](__m512d a, __m512d b) { return _mm512_add_pd(a, b); };
  const auto mul = [](__m512d a, __m512d b) { return _mm512_mul_pd(a, b); };
  const auto set = [](double v) { return _mm512_set1_pd(v); };
  const __m512d ex = sub(x, qx), ey = sub(y, qy), ez = sub(z, qz);
  const __m512d e2 = add(add(mul(ex, ex), mul(ey, ey)), mul(ez, ez));
  // vmaxpd(a, b) is a > b ? a : b, the scalar loop's ternary (a NaN e2 keeps the maximum).
  max_d2 = _mm512_max_pd(e2, max_d2);
  const __m512d X = sub(x, set(g.ox)), Y = sub(y, set(g.oy)), Z = sub(z, set(g.oz));
  constexpr int kFloor = _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC;
  const __m512d fx = _mm512_roundscale_pd(X, kFloor), fy = _mm512_roundscale_pd(Y, kFloor);
  const __m512d fz = _mm512_roundscale_pd(Z, kFloor);
  const auto ge = [](__m512d a, double b) { return _mm512_cmp_pd_mask(a, _mm512_set1_pd(b), _CMP_GE_OQ); };
  const auto le = [](__m512d a, double b) { return _mm512_cmp_pd_mask(a, _mm512_set1_pd(b), _CMP_LE_OQ); };
  const __mmask8 inside = static_cast<__mmask8>(ge(fx, -1.0) & le(fx, g.nx) & ge(fy, -1.0) &
                                                le(fy, g.ny) & ge(fz, -1.0) & le(fz, g.nz));
  const __m512d one = set(1.0);
  const __m512d ax0 = sub(X, fx), ax1 = sub(X, add(fx, one)), ay0 = sub(Y, fy);
  const __m512d ay1 = sub(Y, add(fy, one)), az0 = sub(Z, fz), az1 = sub(Z, add(fz, one));
  const __m512d sx0 = mul(ax0, ax0), sx1 = mul(ax1, ax1), sy0 = mul(ay0, ay0);
  const __m512d sy1 = mul(ay1, ay1), sz0 = mul(az0, az0), sz1 = mul(az1, az1);
  const __mmask8 x0 = ge(fx, 0.0) & le(fx, g.nx - 1.0), x1 = ge(fx, -1.0) & le(fx, g.nx - 2.0);
  const __mmask8 y0 = ge(fy, 0.0) & le(fy, g.ny - 1.0), y1 = ge(fy, -1.0) & le(fy, g.ny - 2.0);
  const __mmask8 z0 = ge(fz, 0.0) & le(fz, g.nz - 1.0), z1 = ge(fz, -1.0) & le(fz, g.nz - 2.0);
  // (dx² + dy²) + dz², in that order, as in scan_node().
  const __m512d s00 = add(sx0, sy0), s10 = add(sx1, sy0), s01 = add(sx0, sy1), s11 = add(sx1, sy1);
  const __mmask8 corner[8] = {
      static_cast<__mmask8>(x0 & y0 & z0 & le(add(s00, sz0), kCover2)),
      static_cast<__mmask8>(x1 & y0 & z0 & le(add(s10, sz0), kCover2)),
      static_cast<__mmask8>(x0 & y1 & z0 & le(add(s01, sz0), kCover2)),
      static_cast<__mmask8>(x1 & y1 & z0 & le(add(s11, sz0), kCover2)),
      static_cast<__mmask8>(x0 & y0 & z1 & le(add(s00, sz1), kCover2)),
      static_cast<__mmask8>(x1 & y0 & z1 & le(add(s10, sz1), kCover2)),
      static_cast<__mmask8>(x0 & y1 & z1 & le(add(s01, sz1), kCover2)),
      static_cast<__mmask8>(x1 & y1 & z1 & le(add(s11, sz1), kCover2))};
  __m512i mask = _mm512_setzero_si512();
  for (int k = 0; k < 8; ++k)
    mask = _mm512_mask_or_epi64(mask, corner[k], mask, _mm512_set1_epi64(std::int64_t{1} << k));
  // (fx + 1) + (nx + 2) ((fy + 1) + (ny + 2) (fz + 1)): exact small integers, as in scan_node().
  const __m512d cell = add(add(fx, one), mul(set(g.nx + 2.0), add(add(fy, one), mul(set(g.ny + 2.0), add(fz, one)))));
  const __m512i c = _mm512_cvttpd_epi64(_mm512_maskz_mov_pd(inside, cell));
  const __mmask8 keep = static_cast<__mmask8>(inside & _mm512_test_epi64_mask(mask, mask));
  return _mm512_maskz_or_epi64(keep, _mm512_slli_epi64(c, 8), mask);
}
#endif

}  // namespace

double ShellCoupling::scan_positions(const double* positions) {
  LBMLSM_CHECK(positions != nullptr, "ShellCoupling: null positions");
  const std::int64_t n = n_;
  const ScanBox box{grid_.origin().x(), grid_.origin().y(), grid_.origin().z(),
                    static_cast<double>(grid_.nx()), static_cast<double>(grid_.ny()),
                    static_cast<double>(grid_.nz())};
  const int threads = n > kParallelNodes ? std::max(1, omp_get_max_threads()) : 1;
  if (static_cast<int>(cover_changes_.size()) < threads)
    cover_changes_.resize(static_cast<std::size_t>(threads));
  // All lists, also those of threads a larger team used before: apply_coverage_changes() reads
  // every list.
  for (std::vector<CoverChange>& changes : cover_changes_) changes.clear();
  const double* built = built_.data();
  const std::uint64_t* keys = cover_key_.data();
  double max_d2 = 0.0;
  std::int64_t bad = 0;
  // Each thread takes a contiguous range of LSM nodes in the caller's order (contiguous reads of
  // the positions) and keeps only the nodes whose covered set changed (a few hundred per step
  // out of 2e5), in ascending order. The counts the changes update commute, so neither the
  // thread count nor the order of the nodes changes the result.
#pragma omp parallel num_threads(threads) reduction(max : max_d2) reduction(+ : bad)
  {
    const int t = omp_get_thread_num(), nt = omp_get_num_threads();
    std::vector<CoverChange>& changes = cover_changes_[static_cast<std::size_t>(t)];
    const std::int64_t j0 = n * t / nt, j1 = n * (t + 1) / nt;
    std::int64_t j = j0;
#if defined(__AVX512F__) && defined(__AVX512DQ__)
    // Groups of 8 nodes; the scalar loop below takes the last < 8 of the range. Measured at
    // paper scale (bench_classify, docs/performance.md): GCC left the scalar loop unvectorised.
    __m512d vmax = _mm512_setzero_pd();
    for (; j + 8 <= j1; j += 8) {
      const __m512i key = scan8(positions + 3 * j, built + 3 * j, box, bad, vmax);
      const __m512i old = _mm512_loadu_si512(keys + j);
      for (unsigned d = _mm512_cmpneq_epu64_mask(key, old); d != 0; d &= d - 1) {
        const int l = __builtin_ctz(d);
        alignas(64) std::uint64_t k8[8];
        _mm512_store_si512(k8, key);
        changes.push_back(CoverChange{static_cast<I32>(j + l), k8[l]});
      }
    }
    max_d2 = std::max(max_d2, _mm512_reduce_max_pd(vmax));  // exact: e2 ≥ 0, no NaN kept
#endif
    for (; j < j1; ++j) {
      bool b = false;
      double e2 = 0.0;
      const double* p = positions + 3 * j;
      const double* q = built + 3 * j;
      const std::uint64_t key = scan_node(p[0], p[1], p[2], q[0], q[1], q[2], box, b, e2);
      bad += b ? 1 : 0;
      max_d2 = e2 > max_d2 ? e2 : max_d2;
      if (key != keys[j]) changes.push_back(CoverChange{static_cast<I32>(j), key});
    }
  }
  LBMLSM_CHECK(bad == 0, "ShellCoupling: " << bad << " interface nodes have non-finite positions");
  return max_d2;
}

}  // namespace lbmlsm::fluid
