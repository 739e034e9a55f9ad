#pragma once
// Internal to the Eq. (13)/(16) passes of ShellCoupling (shell_coupling_mapping.cpp,
// shell_coupling_node_groups.cpp): the 4- and 8-lane double vectors, the one weight expression
// of Eqs. (13) and (16) that every 8-lane pass uses, and the part of a block list that one
// Eq. (16) thread owns. Both including files are compiled with -ffp-contract=off.
#if defined(__AVX512F__) || defined(__FMA__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <cstdint>

namespace lbmlsm::fluid::mapping {

// Four- and eight-lane double vectors (GCC vector extensions; AVX2 / AVX-512 with
// -march=native; without AVX-512 an 8-lane vector is two 4-lane halves, same results).
typedef double V4 __attribute__((vector_size(32)));
typedef long long M4 __attribute__((vector_size(32)));
typedef double V8 __attribute__((vector_size(64)));
typedef long long M8 __attribute__((vector_size(64)));

inline V4 splat(double v) {
  return V4{v, v, v, v};
}
inline V8 splat8(double v) {
  return V8{v, v, v, v, v, v, v, v};
}
/// value where mask is set, +0 elsewhere.
inline V4 select(M4 mask, V4 value) {
  return reinterpret_cast<V4>(reinterpret_cast<M4>(value) & mask);
}
inline V8 select(M8 mask, V8 value) {
  return reinterpret_cast<V8>(reinterpret_cast<M8>(value) & mask);
}
/// Fixed-order combination of the lanes.
inline double reduce(V4 v) {
  return (v[0] + v[1]) + (v[2] + v[3]);
}
inline double reduce(V8 v) {
  return ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]));
}
inline V4 load4(const double* p) {
  V4 v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}
inline void store4(double* p, V4 v) {
  __builtin_memcpy(p, &v, sizeof v);
}
/// Aligned 8-lane load / store (pos4_, vel4_, force4_ are cache-line aligned, blocks of 24).
inline V8 load8(const double* p) {
  return *static_cast<const V8*>(__builtin_assume_aligned(p, 64));
}
inline void store8(double* p, V8 v) {
  *static_cast<V8*>(__builtin_assume_aligned(p, 64)) = v;
}

/// a·b + c with one rounding (IEEE fused multiply-add: the same bits on every CPU; written out,
/// not left to -ffp-contract, so that both passes contract the same way).
inline V8 fma8(V8 a, V8 b, V8 c) {
#if defined(__AVX512F__)
  return _mm512_fmadd_pd(a, b, c);
#elif defined(__FMA__)  // e.g. -march=x86-64-v3 (valgrind): two 4-lane halves, same bits
  V4 a0, a1, b0, b1, c0, c1;
  __builtin_memcpy(&a0, &a, 32);
  __builtin_memcpy(&a1, reinterpret_cast<const char*>(&a) + 32, 32);
  __builtin_memcpy(&b0, &b, 32);
  __builtin_memcpy(&b1, reinterpret_cast<const char*>(&b) + 32, 32);
  __builtin_memcpy(&c0, &c, 32);
  __builtin_memcpy(&c1, reinterpret_cast<const char*>(&c) + 32, 32);
  const V4 r0 = _mm256_fmadd_pd(a0, b0, c0), r1 = _mm256_fmadd_pd(a1, b1, c1);
  V8 r;
  __builtin_memcpy(&r, &r0, 32);
  __builtin_memcpy(reinterpret_cast<char*>(&r) + 32, &r1, 32);
  return r;
#else
  V8 r;
  for (int l = 0; l < 8; ++l) r[l] = __builtin_fma(a[l], b[l], c[l]);
  return r;
#endif
}

/// d² = |x_j − r_b|² of 8 LSM nodes at the offsets (dx, dy, dz) = x_j − r_b (+inf for padding).
inline V8 distance2_8(V8 dx, V8 dy, V8 dz) {
  return fma8(dz, dz, fma8(dy, dy, dx * dx));
}
/// The lanes of d2 within the cutoff (d2 ≤ d2max = D²) as bits, lane l at bit l.
inline unsigned within8(V8 d2, V8 d2max) {
#if defined(__AVX512F__)
  return _mm512_cmp_pd_mask(d2, d2max, _CMP_LE_OQ);
#else
  unsigned m = 0;
  for (int l = 0; l < 8; ++l) m |= (d2[l] <= d2max[l] ? 1u : 0u) << l;
  return m;
#endif
}
/// 1/d2 in the lanes of `mask` (IEEE division), +0 in the others.
inline V8 reciprocals8(unsigned mask, V8 d2) {
#if defined(__AVX512F__)
  return _mm512_maskz_div_pd(static_cast<__mmask8>(mask), _mm512_set1_pd(1.0), d2);
#else
  const V8 r = 1.0 / d2;
  V8 w;
  for (int l = 0; l < 8; ++l) w[l] = (mask >> l) & 1u ? r[l] : 0.0;
  return w;
#endif
}

/// Eq. (13)/(16) weights of 8 LSM nodes at the offsets (dx, dy, dz) = x_j − r_b from a link
/// midpoint r_b: 1/d² within D (d2max = D²), +0 beyond (and for the +inf padding). The one
/// expression every 8-lane pass uses, so that Eqs. (13) and (16) agree bit for bit on which
/// nodes lie within D and on their weights (Σ_j weight_j / Σ_k weight_k = 1 to round-off).
/// PerNode evaluates it in its parts (distance2_8, within8, reciprocals8), the same operations,
/// to keep the lane mask: it lists the blocks with a lane within D for Eq. (16).
inline V8 weights8(V8 dx, V8 dy, V8 dz, V8 d2max) {
  const V8 d2 = distance2_8(dx, dy, dz);
  return reciprocals8(within8(d2, d2max), d2);
}
/// The same for the block of 8 LSM nodes at p (x at p, y at p + 8, z at p + 16) seen from the
/// midpoint (mx, my, mz).
inline V8 weights8(const double* p, V8 mx, V8 my, V8 mz, V8 d2max) {
  return weights8(load8(p) - mx, load8(p + 8) - my, load8(p + 16) - mz, d2max);
}

/// [begin, end) of an ascending list of block indices.
struct BlockSpan {
  const std::int32_t* begin;
  const std::int32_t* end;
  bool empty() const { return begin == end; }
};

/// The blocks of the ascending list (list, count) that lie in [lo, hi): the blocks one Eq. (16)
/// thread owns. Empty if none.
inline BlockSpan blocks_within(const std::int32_t* list, std::int32_t count, std::int32_t lo,
                               std::int32_t hi) {
  if (count == 0 || list[0] >= hi || list[count - 1] < lo) return {list, list};
  const std::int32_t* k = list[0] >= lo ? list : std::lower_bound(list, list + count, lo);
  const std::int32_t* k_end =
      list[count - 1] < hi ? list + count : std::lower_bound(k, list + count, hi);
  return {k, k_end};
}

}  // namespace lbmlsm::fluid::mapping
