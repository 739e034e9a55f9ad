// FastFluidLattice::fluid_moments(): ρ, j (Eq. 2), kinetic energy and the guards' extremes over the
// FLUID nodes in one pass over the kernel's fluid segments, in either AA layout, with the
// summation order of FluidMoments (so it equals reference_fluid_moments() bit for bit, for any
// thread count). Compiled with -ffp-contract=off (CMakeLists.txt), like fluid_moments.cpp.
#include <omp.h>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <type_traits>
#include <vector>

#include "lbmlsm/fluid/fast_fluid_lattice.hpp"

namespace lbmlsm::fluid {

namespace {

constexpr int Q = D3Q19::Q;
constexpr Index kBlock = FluidMoments::kBlock;
/// Nodes per chunk: the vectorised moments of a chunk go to the stack (7 × 8 × kChunk bytes,
/// inside L1), then the serial, order-fixed sums read them.
constexpr Index kChunk = 128;
/// Nodes per vector (AVX-512: 8 doubles); kChunk is a multiple of it.
constexpr Index kLanes = 8;
static_assert(kChunk % kLanes == 0);
// Software prefetch (AVX-512 pass only): each vector of 8 nodes prefetches the 19 streams
// kPrefetch nodes ahead. At paper scale the pass is bound by memory (≈ 58 MB of f_i per
// reading; the fluid's rows are ≈ 60-node pieces of 118-node box rows): a bare sum of the 19
// loads took 0.85–1.0 of the whole pass's CPU time. Of the distances tried (64 … 1024 nodes,
// bench_moments, paper scale, 1 thread, alternating on a loaded machine), 128 was the best,
// ≈ 0.75 of the CPU time without prefetch. What runs past a segment's end lands on the next
// row's segment, which the pass reads next. (The portable loop, bound by its arithmetic,
// measured no gain from prefetching 384 nodes ahead.)
constexpr Index kPrefetch = 128;

/// Sums the chunk's nodes in node order into `block` (a serial chain per sum by definition of
/// the order), then the chunk's extremes: the first node holding the chunk's extreme, looked up
/// only if it beats the block's so far (strict, as in add_node: ties keep the lower node).
/// `c` is the chunk's first node; the arrays hold its per-node quantities.
void add_chunk(Index c, Index count, const double* rho, const double* jx, const double* jy,
               const double* jz, const double* ke, const double* u2, double chunk_min,
               double chunk_max, FluidMoments& block) {
  double mass = block.mass, mx = block.momentum.x(), my = block.momentum.y(),
         mz = block.momentum.z(), energy = block.kinetic_energy, abs_mass = block.abs_mass;
  for (Index k = 0; k < count; ++k) {
    mass += rho[k];
    mx += jx[k];
    my += jy[k];
    mz += jz[k];
    energy += ke[k];
    abs_mass += std::abs(rho[k]);
  }
  block.fluid_nodes += count;
  block.mass = mass;
  block.momentum = Eigen::Vector3d(mx, my, mz);
  block.kinetic_energy = energy;
  block.abs_mass = abs_mass;
  if (chunk_min < block.min_density) {
    Index k = 0;
    while (!(rho[k] == chunk_min)) ++k;
    block.min_density = rho[k];
    block.min_density_node = c + k;
  }
  if (chunk_max > block.max_u2) {
    Index k = 0;
    while (!(u2[k] == chunk_max)) ++k;
    block.max_u2 = u2[k];
    block.max_u2_node = c + k;
  }
}

#if defined(__AVX512F__) && defined(__AVX512DQ__)
/// Adds nodes [begin, end) of one piece of a segment to `block`, where f_i(node) = p[i][node].
/// Per chunk of nodes: Eq. (2) and the per-node quantities in AVX-512 registers, 8 nodes per
/// vector (each node's arithmetic is exactly that of FluidMoments::add_node and
/// reference_fluid_moments(): sums in order of i, starting from 0), with the chunk's min ρ,
/// max |u|² and whether a node is non-finite (min and max are exact in any order); then
/// add_chunk(). A chunk with a non-finite node (the run is about to stop) takes the
/// node-by-node path.
///
/// Why intrinsics: GCC compiled the portable loop below with 256-bit halves and stack spills.
/// Half of the 48 adds and subtractions of Eq. (2) are written as fused multiply-adds by ±1:
/// fma(f, ±1, a) = round(a ± f) exactly (f·1 is exact; one rounding), the same bits as the add,
/// but issued on the FMA pipes, so that the adds alone do not queue on the two FP add pipes.
void add_piece(const double* const* p, Index begin, Index end, FluidMoments& block) {
  alignas(64) double rho[kChunk], jx[kChunk], jy[kChunk], jz[kChunk], j2[kChunk], ke[kChunk],
      u2[kChunk];
  const __m512d zero = _mm512_setzero_pd(), one = _mm512_set1_pd(1.0), half = _mm512_set1_pd(0.5);
  const __m512d inf = _mm512_set1_pd(std::numeric_limits<double>::infinity());
  const __m512d below = _mm512_set1_pd(-1.0);
  // fpclass categories QNaN | +Inf | −Inf | SNaN: the non-finite values.
  constexpr int kNonFinite = 0x01 | 0x08 | 0x10 | 0x80;
  for (Index c = begin; c < end; c += kChunk) {
    const Index count = std::min(kChunk, end - c);
    __m512d vmin = inf, vmax = below;
    __mmask8 bad = 0;
    for (Index v = 0; v < count; v += kLanes) {
      const Index n = c + v;
      // The last vector of a chunk may run past it: its lanes beyond the chunk are not loaded
      // (masked loads read +0) and are masked out of the extremes; their stored values are
      // never summed.
      const auto in = static_cast<__mmask8>(count - v >= kLanes ? 0xFF : (1u << (count - v)) - 1u);
      const auto f = [&](int i) { return _mm512_maskz_loadu_pd(in, p[i] + n); };
      for (int i = 0; i < Q; ++i)
        _mm_prefetch(reinterpret_cast<const char*>(p[i] + n + kPrefetch), _MM_HINT_T0);
      const auto add = [&](__m512d a, __m512d b) { return _mm512_add_pd(a, b); };
      const auto sub = [&](__m512d a, __m512d b) { return _mm512_sub_pd(a, b); };
      const auto fadd = [&](__m512d a, __m512d b) { return _mm512_fmadd_pd(b, one, a); };
      const auto fsub = [&](__m512d a, __m512d b) { return _mm512_fnmadd_pd(b, one, a); };
      // ρ: f_0 … f_18 in order. j: the f_i with e_ia = ±1 in order of i (d3q19.hpp):
      // x: 1 2 7 8 9 10 11 12 13 14; y: 3 4 7 8 9 10 15 16 17 18; z: 5 6 11 12 13 14 15 16 17 18.
      // ρ and j_y on the add pipes, j_x and j_z as FMAs.
      __m512d r = add(zero, f(0)), x = zero, y = zero, z = zero, g;
      g = f(1), r = add(r, g), x = fadd(x, g);
      g = f(2), r = add(r, g), x = fsub(x, g);
      g = f(3), r = add(r, g), y = add(y, g);
      g = f(4), r = add(r, g), y = sub(y, g);
      g = f(5), r = add(r, g), z = fadd(z, g);
      g = f(6), r = add(r, g), z = fsub(z, g);
      g = f(7), r = add(r, g), x = fadd(x, g), y = add(y, g);
      g = f(8), r = add(r, g), x = fsub(x, g), y = sub(y, g);
      g = f(9), r = add(r, g), x = fadd(x, g), y = sub(y, g);
      g = f(10), r = add(r, g), x = fsub(x, g), y = add(y, g);
      g = f(11), r = add(r, g), x = fadd(x, g), z = fadd(z, g);
      g = f(12), r = add(r, g), x = fsub(x, g), z = fsub(z, g);
      g = f(13), r = add(r, g), x = fadd(x, g), z = fsub(z, g);
      g = f(14), r = add(r, g), x = fsub(x, g), z = fadd(z, g);
      g = f(15), r = add(r, g), y = add(y, g), z = fadd(z, g);
      g = f(16), r = add(r, g), y = sub(y, g), z = fsub(z, g);
      g = f(17), r = add(r, g), y = add(y, g), z = fsub(z, g);
      g = f(18), r = add(r, g), y = sub(y, g), z = fadd(z, g);
      // |j|² = (x² + y²) + z², |u|² = |j|²/ρ² where ρ > 0 (else 0), e = (0.5 |j|²)/ρ, as in
      // FluidMoments::add_node (no contraction: products rounded).
      const __m512d s = add(add(_mm512_mul_pd(x, x), _mm512_mul_pd(y, y)), _mm512_mul_pd(z, z));
      const __mmask8 positive = _mm512_cmp_pd_mask(r, zero, _CMP_GT_OQ);
      const __m512d v2 = _mm512_maskz_div_pd(positive, s, _mm512_mul_pd(r, r));
      const __m512d e = _mm512_div_pd(_mm512_mul_pd(half, s), r);
      // Non-finite ρ or |j|², or a NaN |u|² (ρ² underflowing), as in the portable loop.
      const __mmask8 finite = static_cast<__mmask8>(
          ~(_mm512_fpclass_pd_mask(r, kNonFinite) | _mm512_fpclass_pd_mask(s, kNonFinite)) &
          _mm512_cmp_pd_mask(v2, v2, _CMP_ORD_Q));
      bad = static_cast<__mmask8>(bad | (in & ~finite));
      vmin = _mm512_mask_min_pd(vmin, in, vmin, r);
      vmax = _mm512_mask_max_pd(vmax, in, vmax, v2);
      _mm512_store_pd(rho + v, r);
      _mm512_store_pd(jx + v, x);
      _mm512_store_pd(jy + v, y);
      _mm512_store_pd(jz + v, z);
      _mm512_store_pd(j2 + v, s);
      _mm512_store_pd(ke + v, e);
      _mm512_store_pd(u2 + v, v2);
    }
    if (bad != 0) {  // node by node, exactly as FluidMoments::add_node
      for (Index k = 0; k < count; ++k)
        block.add_node(c + k, rho[k], jx[k], jy[k], jz[k], j2[k], ke[k], u2[k]);
      continue;
    }
    add_chunk(c, count, rho, jx, jy, jz, ke, u2, _mm512_reduce_min_pd(vmin),
              _mm512_reduce_max_pd(vmax), block);
  }
}
#else
/// Adds nodes [begin, end) of one piece of a segment to `block`, where f_i(node) = p[i][node]
/// (portable, without AVX-512, e.g. -march=x86-64-v3: the same bits as the AVX-512 loop above).
/// Per chunk of nodes: Eq. (2) and the per-node quantities, vectorised over the nodes (each
/// node's arithmetic is exactly that of FluidMoments::add_node and reference_fluid_moments():
/// sums in order of i, starting from 0), with the chunk's min ρ, max |u|² and count of
/// non-finite nodes (min and max are exact in any order); then the sums in node order, a
/// serial chain by definition of the order. The extremes' nodes are looked up only when the
/// chunk improves on the block; a chunk with a non-finite node (the run is about to stop) takes
/// the node-by-node path.
void add_piece(const double* const* p, Index begin, Index end, FluidMoments& block) {
  const double* f0 = p[0];
  const double* f1 = p[1];
  const double* f2 = p[2];
  const double* f3 = p[3];
  const double* f4 = p[4];
  const double* f5 = p[5];
  const double* f6 = p[6];
  const double* f7 = p[7];
  const double* f8 = p[8];
  const double* f9 = p[9];
  const double* f10 = p[10];
  const double* f11 = p[11];
  const double* f12 = p[12];
  const double* f13 = p[13];
  const double* f14 = p[14];
  const double* f15 = p[15];
  const double* f16 = p[16];
  const double* f17 = p[17];
  const double* f18 = p[18];
  alignas(64) double rho[kChunk], jx[kChunk], jy[kChunk], jz[kChunk], j2[kChunk], ke[kChunk],
      u2[kChunk];
  for (Index c = begin; c < end; c += kChunk) {
    const Index count = std::min(kChunk, end - c);
    // Whole vectors of kLanes nodes. In the last vector of a piece that ends inside one, the
    // lanes past the piece re-read the piece's last node; they are masked out of the
    // reductions and never summed. (Reading the slots past the piece instead would read, in the
    // fused moments of a step (FastFluidLattice::do_step_with_moments()), slots that another
    // thread's sweep may be writing at the time: a data race for the C++ model and for TSan,
    // even with the value discarded. The AVX-512 loop above uses masked loads.)
    const Index whole = count / kLanes * kLanes;
    double chunk_min = std::numeric_limits<double>::infinity(), chunk_max = -1.0;
    int bad = 0;
    // One vector of nodes c + v … c + v + kLanes − 1; Tail clamps the lanes to the piece.
    auto vector_of_nodes = [&](Index v, auto tail) {
      constexpr bool kTail = decltype(tail)::value;
      double vmin = std::numeric_limits<double>::infinity(), vmax = -1.0;
      int vbad = 0;
#pragma omp simd reduction(min : vmin) reduction(max : vmax) reduction(+ : vbad)
      for (Index l = 0; l < kLanes; ++l) {
        const Index k = v + l;
        const Index n = c + (kTail ? std::min(k, count - 1) : k);
        // ρ: f_0 … f_18 in order. j: the f_i with e_ia = ±1 in order of i (d3q19.hpp):
        // x: 1 2 7 8 9 10 11 12 13 14; y: 3 4 7 8 9 10 15 16 17 18; z: 5 6 11 12 13 14 15 16 17 18.
        // Written in order of i, each f_i used at once by the sums it enters (each sum keeps
        // its order; the loaded f_i need not stay live, which spilled them to the stack).
        double r = 0.0 + f0[n], x = 0.0, y = 0.0, z = 0.0, f;
        f = f1[n], r += f, x += f;
        f = f2[n], r += f, x -= f;
        f = f3[n], r += f, y += f;
        f = f4[n], r += f, y -= f;
        f = f5[n], r += f, z += f;
        f = f6[n], r += f, z -= f;
        f = f7[n], r += f, x += f, y += f;
        f = f8[n], r += f, x -= f, y -= f;
        f = f9[n], r += f, x += f, y -= f;
        f = f10[n], r += f, x -= f, y += f;
        f = f11[n], r += f, x += f, z += f;
        f = f12[n], r += f, x -= f, z -= f;
        f = f13[n], r += f, x += f, z -= f;
        f = f14[n], r += f, x -= f, z += f;
        f = f15[n], r += f, y += f, z += f;
        f = f16[n], r += f, y -= f, z -= f;
        f = f17[n], r += f, y += f, z -= f;
        f = f18[n], r += f, y -= f, z += f;
        const double s = x * x + y * y + z * z;
        const double v2 = r > 0 ? s / (r * r) : 0.0;
        rho[k] = r;
        jx[k] = x;
        jy[k] = y;
        jz[k] = z;
        j2[k] = s;
        ke[k] = 0.5 * s / r;
        u2[k] = v2;
        // A NaN |u|² (ρ² underflowing) would compare differently in a reduction than in the
        // node-order test: counted as bad too.
        const bool in = k < count;
        vbad += (in && !(std::isfinite(r) && std::isfinite(s) && v2 == v2)) ? 1 : 0;
        vmin = std::min(vmin, in ? r : std::numeric_limits<double>::infinity());
        vmax = std::max(vmax, in ? v2 : -1.0);
      }
      // min and max are exact in any order, and the count is an integer: merging per vector
      // changes no bit.
      chunk_min = std::min(chunk_min, vmin);
      chunk_max = std::max(chunk_max, vmax);
      bad += vbad;
    };
    for (Index v = 0; v < whole; v += kLanes) vector_of_nodes(v, std::false_type{});
    if (whole < count) vector_of_nodes(whole, std::true_type{});
    if (bad != 0) {  // node by node, exactly as FluidMoments::add_node
      for (Index k = 0; k < count; ++k)
        block.add_node(c + k, rho[k], jx[k], jy[k], jz[k], j2[k], ke[k], u2[k]);
      continue;
    }
    add_chunk(c, count, rho, jx, jy, jz, ke, u2, chunk_min, chunk_max, block);
  }
}

#endif

}  // namespace

FluidMoments FastFluidLattice::block_moments(Index b, bool swapped) const {
  // Where f_i of the nodes of a segment live, as a base pointer indexed by the node: slot i of
  // the node itself (natural layout), or slot opposite(i) of r − e_i = r + e_opposite(i)
  // (swapped layout), the segment's constant offset.
  const Index block_begin = b * kBlock, block_end = std::min(grid_.size(), block_begin + kBlock);
  const double* data = data_.get();
  // Segments are ordered by node index (row, then x) and disjoint: the first one that reaches
  // into the block.
  auto s = std::partition_point(segments_.begin(), segments_.end(),
                                [&](const Segment& seg) { return seg.end <= block_begin; });
  FluidMoments block;
  std::array<const double*, Q> p{};
  for (; s != segments_.end() && s->begin < block_end; ++s) {
    for (int i = 0; i < Q; ++i) {
      const auto ui = static_cast<std::size_t>(i);
      if (!swapped) {
        p[ui] = data + ui * stride_;
      } else {
        const auto k = static_cast<std::size_t>(D3Q19::opposite[ui]);
        p[ui] = data + k * stride_ + s->offset[k];
      }
    }
    add_piece(p.data(), std::max(s->begin, block_begin), std::min(s->end, block_end), block);
  }
  return block;
}

FluidMoments FastFluidLattice::fluid_moments() const {
  const Index blocks = (grid_.size() + kBlock - 1) / kBlock;
  std::vector<FluidMoments> partial(static_cast<std::size_t>(blocks));
  const bool swapped = swapped_;
#pragma omp parallel for schedule(dynamic, 4) if (fluid_node_count() > parallel_threshold)
  for (Index b = 0; b < blocks; ++b) partial[static_cast<std::size_t>(b)] = block_moments(b, swapped);
  FluidMoments all;
  for (const FluidMoments& block : partial) all.add_block(block);
  return all;
}

}  // namespace lbmlsm::fluid
