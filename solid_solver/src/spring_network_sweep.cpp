/// @file spring_network_sweep.cpp
/// The plane-sweep spring kernel of SpringNetwork (see spring_network.hpp): bond runs evaluated
/// once per spring, with a carry into the next plane (the runs and sweep_planes:
/// spring_network_sweep.hpp; the fused velocity-Verlet sweep: spring_network_verlet.cpp).
#include <omp.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/solid/spring_network.hpp"
#include "spring_network_detail.hpp"
#include "spring_network_sweep.hpp"

namespace lbmlsm::solid {

using namespace detail;

std::vector<std::size_t> SpringNetwork::plane_partition(int threads) const {
  // Contiguous plane ranges of about equal node counts, at least two planes each (the fused
  // Verlet sweep defers the drift of a thread's first plane, which must not be the plane the
  // next thread reads for its carry), so fewer threads than planes / 2 are used.
  const std::size_t planes = plane_begin_.size() - 1;
  const std::size_t used = std::max<std::size_t>(
      1, std::min<std::size_t>(static_cast<std::size_t>(threads), planes / 2));
  std::vector<std::size_t> bounds(static_cast<std::size_t>(threads) + 1, planes);
  bounds[0] = 0;
  std::size_t q = 0;
  for (std::size_t t = 1; t < used; ++t) {
    const std::size_t target = node_count_ * t / used;  // nodes before thread t
    while (q < planes && plane_begin_[q] < target) ++q;
    q = std::min(std::max(q, bounds[t - 1] + 2), planes - 2 * (used - t));
    bounds[t] = q;
  }
  return bounds;
}

void SpringNetwork::carry_into(const NodeArrays& positions, std::size_t q, double* carry,
                               std::size_t stride) const {
  const std::size_t base = plane_begin_[q];
  const std::size_t len = plane_begin_[q + 1] - base;
  std::fill(carry, carry + len, 0.0);
  std::fill(carry + stride, carry + stride + len, 0.0);
  std::fill(carry + 2 * stride, carry + 2 * stride + len, 0.0);
  if (q == 0) return;
  const double* px = positions.x.data();
  const double* py = positions.y.data();
  const double* pz = positions.z.data();
  const double k = spring_constant_;
  const double* kh = half_constants_.data();
  // Exactly the j-end updates of the up runs of plane q − 1, in the sweep's order.
  for (std::size_t r = run_begin_[2 * q - 1]; r < run_begin_[2 * q]; ++r) {
    const BondRun& b = runs_[r];
    double* g = carry + (static_cast<std::size_t>(b.j) - base);
    if (kh != nullptr) {
      run_disjoint<false, true>(b.length, k, kh + b.i, kh + b.j, kRestLength[b.slot], px + b.i,
                                py + b.i, pz + b.i, px + b.j, py + b.j, pz + b.j, nullptr, nullptr,
                                nullptr, g, g + stride, g + 2 * stride);
    } else {
      run_disjoint<false, false>(b.length, k, nullptr, nullptr, kRestLength[b.slot], px + b.i,
                                 py + b.i, pz + b.i, px + b.j, py + b.j, pz + b.j, nullptr, nullptr,
                                 nullptr, g, g + stride, g + 2 * stride);
    }
  }
}

void SpringNetwork::compute_spring_forces(const NodeArrays& positions, NodeArrays& forces) const {
  LBMLSM_CHECK(positions.size() == node_count_, "spring forces: positions hold "
                                                    << positions.size() << " nodes, network has "
                                                    << node_count_);
  if (!sweepable_) {
    reference_spring_forces(positions, forces);
    return;
  }
  forces.resize(node_count_);  // no-op (no allocation) once sized
  const bool parallel = node_count_ >= SpringNetwork::kMinParallelNodes;
#pragma omp parallel if (parallel)
  {
    const std::vector<std::size_t> bounds = plane_partition(omp_get_num_threads());
    const auto t = static_cast<std::size_t>(omp_get_thread_num());
    if (bounds[t] < bounds[t + 1]) {
      PlaneBuffers buffers(max_plane_nodes_);
      carry_into(positions, bounds[t], buffers.first, buffers.stride);
      const auto store = [&](std::size_t q, const double* fx, const double* fy, const double* fz) {
        const std::size_t base = plane_begin_[q];
        const std::size_t len = plane_begin_[q + 1] - base;
        std::copy(fx, fx + len, forces.x.data() + base);
        std::copy(fy, fy + len, forces.y.data() + base);
        std::copy(fz, fz + len, forces.z.data() + base);
      };
      const auto nothing = [](std::size_t) {};
      if (half_constants_.empty()) {
        sweep_planes<false, false>(positions, bounds[t], bounds[t + 1], buffers.first,
                                   buffers.second, buffers.stride, nothing, store, nullptr,
                                   nullptr);
      } else {
        sweep_planes<true, false>(positions, bounds[t], bounds[t + 1], buffers.first,
                                  buffers.second, buffers.stride, nothing, store, nullptr,
                                  nullptr);
      }
    }
  }
}

}  // namespace lbmlsm::solid
