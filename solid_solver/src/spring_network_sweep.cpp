/// @file spring_network_sweep.cpp
/// The plane-sweep spring kernel and the fused velocity-Verlet sweep of SpringNetwork (see
/// spring_network.hpp): bond runs evaluated once per spring, with a carry into the next plane.
#include "lbmlsm/solid/spring_network.hpp"

#include <omp.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <utility>

#include "deterministic_sum.hpp"
#include "lbmlsm/common/check.hpp"
#include "lbmlsm/solid/wall_force.hpp"

#include "spring_network_detail.hpp"

namespace lbmlsm::solid {

using namespace detail;

namespace {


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
    const double dx = xj[l] - xi[l];
    const double dy = yj[l] - yi[l];
    const double dz = zj[l] - zi[l];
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
    const double dx = xj[l] - xi[l];
    const double dy = yj[l] - yi[l];
    const double dz = zj[l] - zi[l];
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
// persist), so a sweep does not allocate and zero-fill ≈ 1 MB per thread on every advance():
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

}  // namespace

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

template <bool kScaled, bool kEnergy, class Prepare, class Finish>
void SpringNetwork::sweep_planes(const NodeArrays& positions, std::size_t q_begin,
                                 std::size_t q_end, double* carry, double* next, std::size_t stride,
                                 Prepare&& prepare, Finish&& finish, double* energy_factors,
                                 double* node_energy) const {
  const double* px = positions.x.data();
  const double* py = positions.y.data();
  const double* pz = positions.z.data();
  const double k = spring_constant_;
  // ½k of every bond without scales: ea = (½k)(|d| − r0), as run_disjoint would store it.
  // Keeping only eb halves the plane's energy rows (9 × 8 B per node instead of 18 × 8 B), so
  // they stay in the L2 cache with the force buffers.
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

void SpringNetwork::velocity_verlet(NodeArrays& positions, NodeArrays& velocities,
                                    NodeArrays* accelerations, NodeArrays& spring_forces,
                                    const NodeArrays& external_forces, double dt, int substeps,
                                    const WallSweep* wall, const StepOutputs* outputs) const {
  const std::size_t n = node_count_;
  // The unfused path keeps a(t) in its textbook loops: it needs the array.
  LBMLSM_CHECK(sweepable_ || accelerations != nullptr,
               "velocity Verlet: the unfused path needs the accelerations array");
  if (accelerations != nullptr) accelerations->resize(n);  // no-op (no allocation) once sized
  LBMLSM_CHECK(positions.size() == n && velocities.size() == n && spring_forces.size() == n &&
                   external_forces.size() == n,
               "velocity Verlet: state arrays hold "
                   << positions.size() << ", " << velocities.size() << ", "
                   << spring_forces.size() << ", " << external_forces.size()
                   << " nodes, network has " << n);
  LBMLSM_CHECK(substeps >= 1 && std::isfinite(dt) && dt > 0.0,
               "velocity Verlet: " << substeps << " steps of dt = " << dt);
  const StepOutputs out = outputs != nullptr ? *outputs : StepOutputs{};
  double* energy = nullptr;
  if (out.node_energy != nullptr) {
    out.node_energy->resize(n);  // no-op (no allocation) once sized
    energy = out.node_energy->data();
  }
  StepOutputs gather;  // the gather part alone (null ids: none)
  if (out.gather_ids != nullptr) {
    LBMLSM_ASSERT(out.gather_plane_first != nullptr && out.gather_positions != nullptr &&
                  out.gather_velocities != nullptr);
    gather = out;
    gather.node_energy = nullptr;
  }
  if (wall == nullptr) {
    velocity_verlet_steps<false>(positions, velocities, accelerations, spring_forces,
                                 external_forces, dt, substeps, WallSweep{}, energy, gather);
  } else {
    LBMLSM_ASSERT(wall->wall != nullptr && wall->force_x != nullptr &&
                  wall->plane_near != nullptr && wall->plane_min_x != nullptr);
    velocity_verlet_steps<true>(positions, velocities, accelerations, spring_forces,
                                external_forces, dt, substeps, *wall, energy, gather);
  }
  // Without the plane sweep the steps use the reference kernel: the outputs separately.
  if (!sweepable_) {
    if (energy != nullptr) fill_node_energies(positions, energy);
    if (gather.gather_ids != nullptr) {
      for (std::size_t k = 0; k < gather.gather_plane_first[1]; ++k) {
        const auto i = static_cast<std::size_t>(gather.gather_ids[k]);
        gather.gather_positions[3 * k] = positions.x[i];
        gather.gather_positions[3 * k + 1] = positions.y[i];
        gather.gather_positions[3 * k + 2] = positions.z[i];
        gather.gather_velocities[3 * k] = velocities.x[i];
        gather.gather_velocities[3 * k + 1] = velocities.y[i];
        gather.gather_velocities[3 * k + 2] = velocities.z[i];
      }
    }
  }
}

template <bool kWall>
void SpringNetwork::velocity_verlet_steps(NodeArrays& positions, NodeArrays& velocities,
                                          NodeArrays* accelerations, NodeArrays& spring_forces,
                                          const NodeArrays& external_forces, double dt,
                                          int substeps, const WallSweep& wall,
                                          double* node_energy, const StepOutputs& gather) const {
  const std::size_t n = node_count_;
  const double inv_m = 1.0 / node_mass_;
  const double half_dt = 0.5 * dt;
  double* x = positions.x.data();
  double* y = positions.y.data();
  double* z = positions.z.data();
  double* vx = velocities.x.data();
  double* vy = velocities.y.data();
  double* vz = velocities.z.data();
  // a(t) is stored only if asked for (null: the last kick uses it without keeping it).
  double* ax = accelerations != nullptr ? accelerations->x.data() : nullptr;
  double* ay = accelerations != nullptr ? accelerations->y.data() : nullptr;
  double* az = accelerations != nullptr ? accelerations->z.data() : nullptr;
  double* fx = spring_forces.x.data();
  double* fy = spring_forces.y.data();
  double* fz = spring_forces.z.data();
  const double* ex = external_forces.x.data();
  const double* ey = external_forces.y.data();
  const double* ez = external_forces.z.data();
  double* wx = wall.force_x;  // wall force (x only), kWall
  const bool parallel = n >= SpringNetwork::kMinParallelNodes;
  // Eqs. (18)–(19) on the nodes [b, e) at their current positions, with the velocity they have
  // now (the half-step velocity: the kick that follows a force evaluation has not happened yet).
  // The attraction of Eq. (19) is limited to stopping the node within the step (WallForce).
  const double stop = node_mass_ / dt;
  // other[l]: the spring force of node b + l (g: plane-local or global) plus the external one.
  const auto wall_forces = [&](std::size_t b, std::size_t e, const double* g) {
    const WallForce& law = *wall.wall;
    for (std::size_t i = b; i < e; ++i) wx[i] = law.force(x[i], vx[i], g[i - b] + ex[i], stop);
  };
  const auto plane_min = [&](std::size_t q) {
    double m = std::numeric_limits<double>::infinity();
    for (std::size_t i = plane_begin(q); i < plane_begin(q + 1); ++i) m = std::min(m, x[i]);
    wall.plane_min_x[q] = m;
  };

  if (!sweepable_) {
    // Unfused textbook velocity Verlet with the reference kernel (node order not sorted by x).
    const Index nn = static_cast<Index>(n);
    const double half_dt2 = 0.5 * dt * dt;
    for (int step = 0; step < substeps; ++step) {
#pragma omp parallel for schedule(static) if (parallel)
      for (Index i = 0; i < nn; ++i) {
        if constexpr (kWall) {
          ax[i] = (fx[i] + ex[i] + wx[i]) * inv_m;
        } else {
          ax[i] = (fx[i] + ex[i]) * inv_m;
        }
        ay[i] = (fy[i] + ey[i]) * inv_m;
        az[i] = (fz[i] + ez[i]) * inv_m;
        x[i] += vx[i] * dt + ax[i] * half_dt2;
        y[i] += vy[i] * dt + ay[i] * half_dt2;
        z[i] += vz[i] * dt + az[i] * half_dt2;
        vx[i] += ax[i] * half_dt;
        vy[i] += ay[i] * half_dt;
        vz[i] += az[i] * half_dt;
      }
      reference_spring_forces(positions, spring_forces);
      if constexpr (kWall) {
        if (wall.plane_near[0]) wall_forces(0, n, fx);
      }
#pragma omp parallel for schedule(static) if (parallel)
      for (Index i = 0; i < nn; ++i) {
        if constexpr (kWall) {
          ax[i] = (fx[i] + ex[i] + wx[i]) * inv_m;
        } else {
          ax[i] = (fx[i] + ex[i]) * inv_m;
        }
        ay[i] = (fy[i] + ey[i]) * inv_m;
        az[i] = (fz[i] + ez[i]) * inv_m;
        vx[i] += ax[i] * half_dt;
        vy[i] += ay[i] * half_dt;
        vz[i] += az[i] * half_dt;
      }
    }
    if constexpr (kWall) plane_min(0);
    return;
  }

  // Leapfrog form of Eq. (11), one sweep per step: a = (F + F_ext)/M at the current positions,
  // then v += aΔt (the last half kick of one step and the first of the next; ½aΔt on the
  // first and last), then r += vΔt. A plane's force needs only its own and the next plane's
  // positions (the springs to the previous plane were evaluated with the previous plane, into
  // the carry), so a plane is drifted as soon as its force is known, except each thread's first
  // plane, which the previous thread still reads: its drift waits for the next step's barrier.
  // The wall force of a plane needs only that plane's positions and velocities, so it is
  // evaluated in the same place, just before the plane's kick.
  // The first half kick and drift (with a(t) from the entry spring forces and this coupling
  // step's external forces) are pipelined the same way into the first sweep: plane q + 1 is
  // kicked and drifted just before plane q's forces are evaluated (they read its positions), so
  // the sweep finds its r and v in the cache instead of a pass of its own streaming the whole
  // state first (with one substep per coupling step, the filled scene's, that pass was ≈ 1/6
  // of the step). Only each thread's first and last planes are drifted before the barrier:
  // the neighbouring threads read them (the carry into a thread's first plane reads the
  // previous thread's last plane; a thread's last plane's runs read the next thread's first).
  // Per node the arithmetic is that of a separate pass, so the bits are the same.
#pragma omp parallel if (parallel)
  {
    const std::vector<std::size_t> bounds = plane_partition(omp_get_num_threads());
    const auto t = static_cast<std::size_t>(omp_get_thread_num());
    const std::size_t q_begin = bounds[t], q_end = bounds[t + 1];
    const bool active = q_begin < q_end;
    const std::size_t i_begin = active ? plane_begin_[q_begin] : 0;
    const std::size_t first_end = active ? plane_begin_[q_begin + 1] : 0;
    PlaneBuffers buffers(active ? max_plane_nodes_ : 0, node_energy != nullptr);
    const auto first_kick_drift = [&](std::size_t q) {
      const std::size_t b = plane_begin_[q], e = plane_begin_[q + 1];
      if constexpr (kWall) {
#pragma omp simd
        for (std::size_t i = b; i < e; ++i) {
          vx[i] += (fx[i] + ex[i] + wx[i]) * inv_m * half_dt;
          vy[i] += (fy[i] + ey[i]) * inv_m * half_dt;
          vz[i] += (fz[i] + ez[i]) * inv_m * half_dt;
          x[i] += vx[i] * dt;
          y[i] += vy[i] * dt;
          z[i] += vz[i] * dt;
        }
      } else {
#pragma omp simd
        for (std::size_t i = b; i < e; ++i) {
          vx[i] += (fx[i] + ex[i]) * inv_m * half_dt;
          vy[i] += (fy[i] + ey[i]) * inv_m * half_dt;
          vz[i] += (fz[i] + ez[i]) * inv_m * half_dt;
          x[i] += vx[i] * dt;
          y[i] += vy[i] * dt;
          z[i] += vz[i] * dt;
        }
      }
    };
    if (active) {
      first_kick_drift(q_begin);
      if (q_end - 1 != q_begin) first_kick_drift(q_end - 1);
    }
    for (int step = 0; step < substeps; ++step) {
      const bool last = step + 1 == substeps;
      const double kick = last ? half_dt : dt;
#pragma omp barrier
      if (active) {
        if (step > 0) {  // the deferred drift of the first plane
#pragma omp simd
          for (std::size_t i = i_begin; i < first_end; ++i) {
            x[i] += vx[i] * dt;
            y[i] += vy[i] * dt;
            z[i] += vz[i] * dt;
          }
        }
        carry_into(positions, q_begin, buffers.first, buffers.stride);
      }
#pragma omp barrier
      if (active) {
        // Step 0: the first kick and drift of the planes strictly between the thread's first and
        // last, one plane ahead of the sweep.
        const auto prepare = [&, step](std::size_t q) {
          if (step == 0 && q + 1 > q_begin && q + 1 + 1 < q_end) first_kick_drift(q + 1);
        };
        const auto finish = [&](std::size_t q, const double* gx, const double* gy,
                                const double* gz) {
                       const std::size_t base = plane_begin_[q];
                       const std::size_t len = plane_begin_[q + 1] - base;
                       if constexpr (kWall) {
                         if (wall.plane_near[q]) wall_forces(base, base + len, gx);
                       }
                       if (last) {  // keep F(r) (and a(t) if asked) for the next coupling step
                         if (ax != nullptr) {
#pragma omp simd
                           for (std::size_t l = 0; l < len; ++l) {
                             const std::size_t i = base + l;
                             if constexpr (kWall) {
                               ax[i] = (gx[l] + ex[i] + wx[i]) * inv_m;
                             } else {
                               ax[i] = (gx[l] + ex[i]) * inv_m;
                             }
                             ay[i] = (gy[l] + ey[i]) * inv_m;
                             az[i] = (gz[l] + ez[i]) * inv_m;
                           }
                         }
                         // The same a(t) expressions, the kick of the step's end from them.
#pragma omp simd
                         for (std::size_t l = 0; l < len; ++l) {
                           const std::size_t i = base + l;
                           fx[i] = gx[l];
                           fy[i] = gy[l];
                           fz[i] = gz[l];
                           double a_x;
                           if constexpr (kWall) {
                             a_x = (gx[l] + ex[i] + wx[i]) * inv_m;
                           } else {
                             a_x = (gx[l] + ex[i]) * inv_m;
                           }
                           const double a_y = (gy[l] + ey[i]) * inv_m;
                           const double a_z = (gz[l] + ez[i]) * inv_m;
                           vx[i] += a_x * kick;
                           vy[i] += a_y * kick;
                           vz[i] += a_z * kick;
                         }
                         if constexpr (kWall) plane_min(q);  // final positions (no drift)
                         if (gather.gather_ids != nullptr) {  // the plane's gathered nodes, final
                           const std::int64_t* ids = gather.gather_ids;
                           double* gp = gather.gather_positions;
                           double* gv = gather.gather_velocities;
                           for (std::size_t k = gather.gather_plane_first[q];
                                k < gather.gather_plane_first[q + 1]; ++k) {
                             const auto i = static_cast<std::size_t>(ids[k]);
                             gp[3 * k] = x[i], gp[3 * k + 1] = y[i], gp[3 * k + 2] = z[i];
                             gv[3 * k] = vx[i], gv[3 * k + 1] = vy[i], gv[3 * k + 2] = vz[i];
                           }
                         }
                         return;
                       }
                       const bool drift = q != q_begin;
#pragma omp simd
                       for (std::size_t l = 0; l < len; ++l) {
                         const std::size_t i = base + l;
                         if constexpr (kWall) {
                           vx[i] += (gx[l] + ex[i] + wx[i]) * inv_m * kick;
                         } else {
                           vx[i] += (gx[l] + ex[i]) * inv_m * kick;
                         }
                         vy[i] += (gy[l] + ey[i]) * inv_m * kick;
                         vz[i] += (gz[l] + ez[i]) * inv_m * kick;
                         if (drift) {
                           x[i] += vx[i] * dt;
                           y[i] += vy[i] * dt;
                           z[i] += vz[i] * dt;
                         }
                       }
                     };
        // The last step's sweep evaluates the bonds at the final positions: there, on request,
        // it also keeps each node's Eq. (8) energy (the elastic energy of the step's end).
        const bool energy = last && node_energy != nullptr;
        double* factors = buffers.energy_factors;
        if (half_constants_.empty()) {
          if (energy) {
            sweep_planes<false, true>(positions, q_begin, q_end, buffers.first, buffers.second,
                                      buffers.stride, prepare, finish, factors, node_energy);
          } else {
            sweep_planes<false, false>(positions, q_begin, q_end, buffers.first, buffers.second,
                                       buffers.stride, prepare, finish, nullptr, nullptr);
          }
        } else {
          if (energy) {
            sweep_planes<true, true>(positions, q_begin, q_end, buffers.first, buffers.second,
                                     buffers.stride, prepare, finish, factors, node_energy);
          } else {
            sweep_planes<true, false>(positions, q_begin, q_end, buffers.first, buffers.second,
                                      buffers.stride, prepare, finish, nullptr, nullptr);
          }
        }
      }
    }
  }
}

}  // namespace lbmlsm::solid
