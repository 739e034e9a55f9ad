// FastFluidLattice::fluid_moments(): ρ, j (Eq. 2), kinetic energy and the guards' extremes over the
// FLUID nodes in one pass over the kernel's fluid segments, in either AA layout, with the
// summation order of FluidMoments (so it equals reference_fluid_moments() bit for bit, for any
// thread count). Compiled with -ffp-contract=off (CMakeLists.txt), like fluid_moments.cpp.
#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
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
// No software prefetch (unlike the lattice kernel): measured on the loaded development
// machine (2 threads, paper-scale sphere, bench_moments, alternating), prefetching the 19
// streams 384 nodes ahead made no difference outside the noise, and it costs ~20 % when the
// state is in the caches.

/// Adds nodes [begin, end) of one piece of a segment to `block`, where f_i(node) = p[i][node].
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
    // Whole vectors of kLanes nodes, the last one running past the piece: those lanes read
    // other nodes' slots (inside the allocation: rows are padded) and are masked out of the
    // reductions and never summed, so no scalar remainder loop is needed.
    const Index padded = (count + kLanes - 1) / kLanes * kLanes;
    double chunk_min = std::numeric_limits<double>::infinity(), chunk_max = -1.0;
    int bad = 0;
    for (Index v = 0; v < padded; v += kLanes) {
#pragma omp simd reduction(min : chunk_min) reduction(max : chunk_max) reduction(+ : bad)
      for (Index l = 0; l < kLanes; ++l) {
        const Index k = v + l, n = c + k;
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
        bad += (in && !(std::isfinite(r) && std::isfinite(s) && v2 == v2)) ? 1 : 0;
        chunk_min = std::min(chunk_min, in ? r : std::numeric_limits<double>::infinity());
        chunk_max = std::max(chunk_max, in ? v2 : -1.0);
      }
    }
    if (bad != 0) {  // node by node, exactly as FluidMoments::add_node
      for (Index k = 0; k < count; ++k)
        block.add_node(c + k, rho[k], jx[k], jy[k], jz[k], j2[k], ke[k], u2[k]);
      continue;
    }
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
    // The first node holding the chunk's extreme, if it beats the block's so far (strict, as
    // in add_node: ties keep the lower node).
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
}

}  // namespace

FluidMoments FastFluidLattice::fluid_moments() const {
  // Where f_i of the nodes of a segment live, as a base pointer indexed by the node: slot i of
  // the node itself (natural layout), or slot opposite(i) of r − e_i = r + e_opposite(i)
  // (swapped layout), the segment's constant offset.
  const Index size = grid_.size();
  const Index blocks = (size + kBlock - 1) / kBlock;
  std::vector<FluidMoments> partial(static_cast<std::size_t>(blocks));
  const double* data = data_.get();
  const std::vector<Segment>& segments = segments_;
  const std::size_t stride = stride_;
  const bool swapped = swapped_;
#pragma omp parallel for schedule(dynamic, 4) if (fluid_node_count() > parallel_threshold)
  for (Index b = 0; b < blocks; ++b) {
    const Index block_begin = b * kBlock, block_end = std::min(size, block_begin + kBlock);
    // Segments are ordered by node index (row, then x) and disjoint: the first one that
    // reaches into the block.
    auto s = std::partition_point(segments.begin(), segments.end(),
                                  [&](const Segment& seg) { return seg.end <= block_begin; });
    FluidMoments block;
    std::array<const double*, Q> p{};
    for (; s != segments.end() && s->begin < block_end; ++s) {
      for (int i = 0; i < Q; ++i) {
        const auto ui = static_cast<std::size_t>(i);
        if (!swapped) {
          p[ui] = data + ui * stride;
        } else {
          const auto k = static_cast<std::size_t>(D3Q19::opposite[ui]);
          p[ui] = data + k * stride + s->offset[k];
        }
      }
      add_piece(p.data(), std::max(s->begin, block_begin), std::min(s->end, block_end), block);
    }
    partial[static_cast<std::size_t>(b)] = block;
  }
  FluidMoments all;
  for (const FluidMoments& block : partial) all.add_block(block);
  return all;
}

}  // namespace lbmlsm::fluid
