/// @file spring_network_verlet.cpp
/// The fused velocity-Verlet sweep of SpringNetwork (Eq. 11, see spring_network.hpp): one plane
/// sweep per LSM step, the force of each plane followed at once by its kick and drift, and on
/// the last step the outputs (energies, gathered interface r and v, the observables' block sums).
#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/solid/spring_network.hpp"
#include "lbmlsm/solid/wall_force.hpp"
#include "spring_network_detail.hpp"
#include "spring_network_sweep.hpp"

namespace lbmlsm::solid {

using namespace detail;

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
  StepOutputs gather = out;  // the gather (null ids: none) and the block sums
  gather.node_energy = nullptr;
  if (out.gather_ids != nullptr) {
    LBMLSM_ASSERT(out.gather_plane_first != nullptr && out.gather_positions != nullptr &&
                  out.gather_velocities != nullptr);
  }
  if (energy == nullptr) gather.node_block_sums = nullptr;  // their last sum is the energy's
  if (gather.node_block_sums != nullptr) {
    LBMLSM_ASSERT(gather.block_done != nullptr && gather.sum_block > 0);
    std::fill(gather.block_done, gather.block_done + (n + gather.sum_block - 1) / gather.sum_block,
              std::uint8_t{0});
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
    // a_i = (F_i + F_ext,i [+ F_wall,i]) / M at the current positions, before the drift and
    // after the new forces.
    const auto acceleration = [&](Index i) {
      if constexpr (kWall) {
        ax[i] = (fx[i] + ex[i] + wx[i]) * inv_m;
      } else {
        ax[i] = (fx[i] + ex[i]) * inv_m;
      }
      ay[i] = (fy[i] + ey[i]) * inv_m;
      az[i] = (fz[i] + ez[i]) * inv_m;
    };
    for (int step = 0; step < substeps; ++step) {
#pragma omp parallel for schedule(static) if (parallel)
      for (Index i = 0; i < nn; ++i) {
        acceleration(i);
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
        acceleration(i);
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
    // The observables' block sums (StepOutputs::node_block_sums) of the blocks that start in
    // this thread's nodes, accumulated node by node as the last sweep finishes each plane.
    std::array<double, 8> block_acc{};
    bool block_open = false;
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
                         if (gather.node_block_sums != nullptr) {
                           // In node order, the terms of LatticeSpringSolver::observables()'s
                           // first pass written as there (the same bits), from L1/L2.
                           // A block opens at its first node (one that starts before the
                           // thread's first node stays closed) and is stored at its last.
                           const std::size_t bs = gather.sum_block;
                           std::array<double, 8>& a = block_acc;
                           for (std::size_t i = base; i < base + len;) {
                             const std::size_t b = i / bs;
                             const std::size_t block_end = std::min((b + 1) * bs, n);
                             const std::size_t stop = std::min(block_end, base + len);
                             if (i == b * bs) a = {}, block_open = true;
                             if (!block_open) {
                               i = stop;
                               continue;
                             }
                             for (; i < stop; ++i) {
                               a[0] += x[i];
                               a[1] += y[i];
                               a[2] += z[i];
                               a[3] += vx[i];
                               a[4] += vy[i];
                               a[5] += vz[i];
                               a[6] += vx[i] * vx[i] + vy[i] * vy[i] + vz[i] * vz[i];
                               a[7] += node_energy[i];
                             }
                             if (stop == block_end) {
                               std::copy(a.begin(), a.end(), gather.node_block_sums + 8 * b);
                               gather.block_done[b] = 1;
                               block_open = false;
                             }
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
