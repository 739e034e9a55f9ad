#pragma once
/// @file spring_network_sweep.hpp
/// The plane sweep's bond-run arithmetic, per-thread plane buffers and SpringNetwork::sweep_planes
/// (a member template), shared by spring_network_sweep.cpp (the force kernel) and
/// spring_network_verlet.cpp (the fused velocity-Verlet sweep). Internal header.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include "lbmlsm/solid/spring_network.hpp"
#include "spring_network_detail.hpp"

namespace lbmlsm::solid {

namespace detail {

// One bond l of a run (the arithmetic both run kinds below share): its vector
// d = r_{j+l} − r_{i+l} into (dx, dy, dz) and its force coefficient c = k_ij (1 − r0/|d|), so that
// t = c d is the force on i + l; with kEnergy also its energy rows ea[l], eb[l] (run_disjoint).
template <bool kScaled, bool kEnergy>
[[gnu::always_inline]] inline double bond_coefficient(
    std::int32_t l, double k, const double* ki, const double* kj, double r0, const double* xi,
    const double* yi, const double* zi, const double* xj, const double* yj, const double* zj,
    double* ea, double* eb, double& dx, double& dy, double& dz) {
  dx = xj[l] - xi[l];
  dy = yj[l] - yi[l];
  dz = zj[l] - zi[l];
  const double r2 = dx * dx + dy * dy + dz * dz + kTinySquaredLength;
  double kb = k;
  if constexpr (kScaled) kb = ki[l] + kj[l];
  const double length = std::sqrt(r2);
  const double c = kb * (1.0 - r0 / length);
  if constexpr (kEnergy) {
    const double stretch = length - r0;
    if constexpr (kScaled) ea[l] = 0.5 * kb * stretch;
    eb[l] = stretch;
  }
  return c;
}

// Eq. (9) for the bonds (i + l, j + l) of one run, l < len: t = k (1 − r0/|d|) d with
// d = r_{j+l} − r_{i+l} is the force on i + l and −t the force on j + l. The arithmetic is that
// of the reference kernel at the i end (tiny term included), so each bond force has the same
// bits in both kernels; the j end gets exactly −t (its bond vector is exactly −d, its |d|² the
// same). Adds t to fi[l] (if kAddI) and subtracts it from fj[l]; the two ranges must not
// overlap (they may lie in the same buffer).
// With kScaled the spring constant of bond l is ki[l] + kj[l] (the two end nodes' half
// constants, SpringNetwork::set_stiffness_scales), else k; the sum is symmetric in i and j, so
// both ends see the same bits.
//
// With kEnergy the run also keeps, per bond, the two factors of its Eq. (8) energy
// ½k_ij(|r_ij| − |r_ij⁰|)²: ea[l] = ½k_ij (|d| − r0) (kScaled only: with one k the node pass
// recomputes it from eb as (½k) eb, the same expression) and eb[l] = |d| − r0, from the |d| of the
// force (|d|² + tiny = |d|² exactly for a real bond); the node's energy is then
// Σ_slots ea·eb in slot order (SpringNetwork::velocity_verlet, node_energy), the bits of
// elastic_energy()'s per-node sum.
template <bool kAddI, bool kScaled, bool kEnergy = false>
[[gnu::always_inline]] inline void run_disjoint(
    std::int32_t len, double k, const double* __restrict ki, const double* __restrict kj,
    double r0, const double* __restrict xi, const double* __restrict yi,
    const double* __restrict zi, const double* __restrict xj, const double* __restrict yj,
    const double* __restrict zj, double* __restrict fix, double* __restrict fiy,
    double* __restrict fiz, double* __restrict fjx, double* __restrict fjy,
    double* __restrict fjz, double* __restrict ea = nullptr, double* __restrict eb = nullptr) {
#pragma omp simd
  for (std::int32_t l = 0; l < len; ++l) {
    double dx, dy, dz;
    const double c = bond_coefficient<kScaled, kEnergy>(l, k, ki, kj, r0, xi, yi, zi, xj, yj, zj,
                                                        ea, eb, dx, dy, dz);
    if constexpr (kAddI) {
      fix[l] += c * dx;
      fiy[l] += c * dy;
      fiz[l] += c * dz;
    }
    fjx[l] -= c * dx;
    fjy[l] -= c * dy;
    fjz[l] -= c * dz;
  }
}

// The same for a run whose i and j ranges overlap in one buffer (slot (0,0,1) along a row,
// j = i + 1): the + ends are updated with the bond forces kept in a stack buffer, then all the
// − ends (node m thus gets +t_m before −t_{m−1}; any fixed order is deterministic).
template <bool kScaled, bool kEnergy = false>
[[gnu::always_inline]] inline void run_overlapping(std::int32_t len, double k, const double* ki,
                                                   const double* kj, double r0,
                                                   const double* xi, const double* yi,
                                                   const double* zi, const double* xj,
                                                   const double* yj, const double* zj, double* fix,
                                                   double* fiy, double* fiz, double* fjx,
                                                   double* fjy, double* fjz,
                                                   double* __restrict ea = nullptr,
                                                   double* __restrict eb = nullptr) {
  alignas(64) double tx[kMaxRun], ty[kMaxRun], tz[kMaxRun];
#pragma omp simd
  for (std::int32_t l = 0; l < len; ++l) {
    double dx, dy, dz;
    const double c = bond_coefficient<kScaled, kEnergy>(l, k, ki, kj, r0, xi, yi, zi, xj, yj, zj,
                                                        ea, eb, dx, dy, dz);
    tx[l] = c * dx;
    ty[l] = c * dy;
    tz[l] = c * dz;
    fix[l] += tx[l];
    fiy[l] += ty[l];
    fiz[l] += tz[l];
  }
#pragma omp simd
  for (std::int32_t l = 0; l < len; ++l) {
    fjx[l] -= tx[l];
    fjy[l] -= ty[l];
    fjz[l] -= tz[l];
  }
}

// Two 64-byte-aligned per-thread plane buffers of 3 components each (x at 0, y at stride, z at
// 2 stride). Alignment makes every plane-local address the same modulo 64 bytes for any thread
// count, so even the compiler's vector/remainder split of each run is thread-count independent;
// the stride is padded so the three components do not alias in the L1 cache.
// With `energy`, also 18 rows of the same stride for the bond energy factors of one plane
// (eb of even slot 2m in row m, ea in row 9 + m if the springs are scaled; run_disjoint).
// The storage is the calling thread's and kept between calls (thread_local: OpenMP's threads
// persist), so a sweep does not allocate and zero-fill ≈ 0.6 MB per thread (paper scale: planes
// of up to ≈ 3 150 nodes) on every advance():
// at paper scale with one substep per coupling step that fill and its page faults were
// ≈ 0.3 ms CPU per step. Nothing reads a buffer entry before the sweep writes it (the carry
// and next planes are cleared per plane; an energy row entry of an absent bond is read but
// discarded by its mask), so what earlier calls left there does not enter any result.
struct PlaneBuffers {
  explicit PlaneBuffers(std::size_t max_plane_nodes, bool energy = false) {
    thread_local std::vector<double> storage;
    stride = (max_plane_nodes + 7) / 8 * 8 + 8;
    if ((stride * sizeof(double)) % 4096 == 0) stride += 8;
    const std::size_t needed = (energy ? 24 : 6) * stride + 8;
    if (storage.size() < needed) storage.resize(needed);
    const auto address = reinterpret_cast<std::uintptr_t>(storage.data());
    first = storage.data() + ((64 - address % 64) % 64) / sizeof(double);
    second = first + 3 * stride;
    if (energy) energy_factors = second + 3 * stride;
  }
  std::size_t stride = 0;
  double* first = nullptr;
  double* second = nullptr;
  double* energy_factors = nullptr;
};

}  // namespace detail

template <bool kScaled, bool kEnergy, class Prepare, class Finish>
void SpringNetwork::sweep_planes(const NodeArrays& positions, std::size_t q_begin,
                                 std::size_t q_end, double* carry, double* next, std::size_t stride,
                                 Prepare&& prepare, Finish&& finish, double* energy_factors,
                                 double* node_energy) const {
  using detail::kRestLength;
  using detail::kSlots;
  using detail::run_disjoint;
  using detail::run_overlapping;
  const double* px = positions.x.data();
  const double* py = positions.y.data();
  const double* pz = positions.z.data();
  const double k = spring_constant_;
  // ½k of every bond without scales: ea = (½k)(|d| − r0), as run_disjoint would store it.
  // Keeping only eb halves the plane's energy rows (9 × 8 B per node instead of 18 × 8 B), so
  // each bond of the last sweep stores one double instead of two.
  const double half_k = 0.5 * k;
  const double* kh = half_constants_.data();  // used only if kScaled
  const auto half = [kh](std::int32_t node) { return kScaled ? kh + node : nullptr; };
  const std::size_t planes = plane_begin_.size() - 1;
  std::size_t base = 0;  // of the plane being swept
  // The energy factor row of run b (plane-local, + end), or null without kEnergy.
  const auto energy_row = [&](const BondRun& b) -> double* {
    if constexpr (!kEnergy) return nullptr;
    return energy_factors + static_cast<std::size_t>(b.slot / 2) * stride +
           (static_cast<std::size_t>(b.i) - base);
  };
  for (std::size_t q = q_begin; q < q_end; ++q) {
    // Node i of plane q: its force starts as the carry (the − ends of the springs from plane
    // q − 1, in run order), then the in-plane runs (+ and − ends, run order), then the + ends of
    // its springs into plane q + 1, whose − ends start that plane's carry in `next`.
    prepare(q);  // e.g. the first drift of plane q + 1, whose positions this plane's runs read
    base = plane_begin_[q];
    double* f = carry;
    const std::size_t next_base = q + 1 < planes ? plane_begin_[q + 1] : node_count_;
    const std::size_t next_len = q + 1 < planes ? plane_begin_[q + 2] - next_base : 0;
    std::fill(next, next + next_len, 0.0);
    std::fill(next + stride, next + stride + next_len, 0.0);
    std::fill(next + 2 * stride, next + 2 * stride + next_len, 0.0);
    for (std::size_t r = run_begin_[2 * q]; r < run_begin_[2 * q + 1]; ++r) {
      const BondRun& b = runs_[r];
      double* fi = f + (static_cast<std::size_t>(b.i) - base);
      double* fj = f + (static_cast<std::size_t>(b.j) - base);
      const bool disjoint = b.j >= b.i + b.length || b.i >= b.j + b.length;
      double* eb = energy_row(b);
      double* ea = kScaled && kEnergy ? eb + 9 * stride : nullptr;
      if (disjoint) {
        run_disjoint<true, kScaled, kEnergy>(b.length, k, half(b.i), half(b.j),
                                             kRestLength[b.slot], px + b.i, py + b.i, pz + b.i,
                                             px + b.j, py + b.j, pz + b.j, fi, fi + stride,
                                             fi + 2 * stride, fj, fj + stride, fj + 2 * stride,
                                             ea, eb);
      } else {
        run_overlapping<kScaled, kEnergy>(b.length, k, half(b.i), half(b.j), kRestLength[b.slot],
                                          px + b.i, py + b.i, pz + b.i, px + b.j, py + b.j,
                                          pz + b.j, fi, fi + stride, fi + 2 * stride, fj,
                                          fj + stride, fj + 2 * stride, ea, eb);
      }
    }
    for (std::size_t r = run_begin_[2 * q + 1]; r < run_begin_[2 * q + 2]; ++r) {
      const BondRun& b = runs_[r];
      double* fi = f + (static_cast<std::size_t>(b.i) - base);
      double* fj = next + (static_cast<std::size_t>(b.j) - next_base);
      double* eb = energy_row(b);
      double* ea = kScaled && kEnergy ? eb + 9 * stride : nullptr;
      run_disjoint<true, kScaled, kEnergy>(b.length, k, half(b.i), half(b.j), kRestLength[b.slot],
                                           px + b.i, py + b.i, pz + b.i, px + b.j, py + b.j,
                                           pz + b.j, fi, fi + stride, fi + 2 * stride, fj,
                                           fj + stride, fj + 2 * stride, ea, eb);
    }
    if constexpr (kEnergy) {
      // Node energy: Σ over its even slots, in slot order, of ½k_ij(|r_ij| − |r_ij⁰|)² (Eq. 8),
      // absent bonds skipped, written as elastic_energy() writes it (e += ea·eb): the same
      // bits as that per-node sum. Every present bond of a node of this plane has its + end
      // here (in-plane and up runs), so its factors were written above.
      const std::uint16_t* mask = even_bond_mask_.data() + base;
      const std::size_t len = plane_begin_[q + 1] - base;
      double* out = node_energy + base;
#pragma omp simd
      for (std::size_t l = 0; l < len; ++l) {
        const unsigned m = mask[l];
        double e = 0.0;
        for (int h = 0; h < kSlots / 2; ++h) {
          const double c = energy_factors[static_cast<std::size_t>(h) * stride + l];
          const double a = kScaled ? energy_factors[static_cast<std::size_t>(9 + h) * stride + l]
                                   : half_k * c;
          e = (m >> h) & 1u ? e + a * c : e;
        }
        out[l] = e;
      }
    }
    finish(q, f, f + stride, f + 2 * stride);
    std::swap(carry, next);
  }
}

}  // namespace lbmlsm::solid
