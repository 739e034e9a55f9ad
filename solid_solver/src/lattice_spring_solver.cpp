#include "lbmlsm/solid/lattice_spring_solver.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

#include "deterministic_sum.hpp"
#include "lbmlsm/common/check.hpp"
#include "lbmlsm/solid/time_step_stability.hpp"

namespace lbmlsm::solid {

namespace {
using Index = std::int64_t;  // signed loop index for OpenMP
// The wall is evaluated on planes whose lowest node is within this distance (Δx) above the
// cutoff: a node moves far less than Δx per coupling step (|v| ≪ 1; advance() checks it).
constexpr double kWallReach = 1.0;
// Velocity Verlet's stability limit ω Δt < 2 and the target of the wall-aware adaptive choice:
// 1.5, below the kAutomaticOmegaDt = 1.8 of a scene without wall, because the wall's U'' is a
// prediction of the deepest approach within the step (adaptive_wall_substeps()).
constexpr double kVerletLimit = 2.0;
constexpr double kTargetOmegaDt = 1.5;
}  // namespace

LatticeSpringSolver::LatticeSpringSolver(SpringNetwork network, int substeps,
                                         double coupling_time_step)
    : network_(std::move(network)),
      substeps_(substeps),
      coupling_time_step_(coupling_time_step),
      time_step_(coupling_time_step / substeps) {
  LBMLSM_CHECK(substeps >= 1, "lattice spring solver: substeps = "
                                  << substeps
                                  << " must be at least 1 (use check_stability() to choose it)");
  LBMLSM_CHECK(std::isfinite(coupling_time_step) && coupling_time_step > 0.0,
               "lattice spring solver: coupling time step " << coupling_time_step
                                                            << " must be positive and finite");
  const std::size_t n = network_.node_count();
  positions_ = network_.reference_positions();
  velocities_.resize(n);
  external_forces_.resize(n);
  spring_forces_.resize(n);
  network_.compute_spring_forces(positions_, spring_forces_);  // zero at the reference state
  refresh_accelerations();
}

void LatticeSpringSolver::check_external_forces() const {
  LBMLSM_CHECK(external_forces_.size() == network_.node_count(),
               "lattice spring solver: external forces hold "
                   << external_forces_.size() << " nodes, network has " << network_.node_count());
}

const NodeArrays& LatticeSpringSolver::accelerations() const {
  if (!accelerations_valid_) refresh_accelerations();
  return accelerations_;
}

void LatticeSpringSolver::refresh_accelerations() const {
  check_external_forces();
  accelerations_.resize(network_.node_count());  // no-op (no allocation) once sized
  const double inv_m = 1.0 / network_.node_mass();
  const Index n = static_cast<Index>(network_.node_count());
  const bool parallel = static_cast<std::size_t>(n) >= SpringNetwork::kMinParallelNodes;
  const double* wx = wall_ ? wall_force_x_.data() : nullptr;
#pragma omp parallel for schedule(static) if (parallel)
  for (Index i = 0; i < n; ++i) {
    // Same expression as the fused kernel's, so a(t) has the same bits either way.
    accelerations_.x[i] = wx != nullptr ? (spring_forces_.x[i] + external_forces_.x[i] + wx[i]) * inv_m
                                        : (spring_forces_.x[i] + external_forces_.x[i]) * inv_m;
    accelerations_.y[i] = (spring_forces_.y[i] + external_forces_.y[i]) * inv_m;
    accelerations_.z[i] = (spring_forces_.z[i] + external_forces_.z[i]) * inv_m;
  }
  accelerations_valid_ = true;
}

void LatticeSpringSolver::set_state(const NodeArrays& positions, const NodeArrays& velocities) {
  const std::size_t n = network_.node_count();
  LBMLSM_CHECK(positions.size() == n && velocities.size() == n,
               "lattice spring solver: state with "
                   << positions.size() << " positions and " << velocities.size()
                   << " velocities, network has " << n << " nodes");
  positions_ = positions;
  velocities_ = velocities;
  node_energy_valid_ = false;
  network_.compute_spring_forces(positions_, spring_forces_);
  if (wall_) evaluate_wall_forces();
  refresh_accelerations();
}

void LatticeSpringSolver::restore_state(const NodeArrays& positions, const NodeArrays& velocities,
                                        const NodeArrays& external_forces, long long lsm_steps) {
  LBMLSM_CHECK(external_forces.size() == network_.node_count() && lsm_steps >= 0,
               "lattice spring solver: restored state with " << external_forces.size()
                                                             << " external forces and " << lsm_steps
                                                             << " steps, network has "
                                                             << network_.node_count() << " nodes");
  external_forces_ = external_forces;
  lsm_steps_ = lsm_steps;
  set_state(positions, velocities);
}

void LatticeSpringSolver::apply_radial_strain(const Eigen::Vector3d& center, double strain) {
  LBMLSM_CHECK(std::isfinite(strain) && strain > -1.0,
               "radial strain " << strain << " must be finite and > -1");
  const NodeArrays& X = network_.reference_positions();
  const double s = 1.0 + strain;
  const std::size_t n = network_.node_count();
  for (std::size_t i = 0; i < n; ++i) {
    positions_.x[i] = center.x() + s * (X.x[i] - center.x());
    positions_.y[i] = center.y() + s * (X.y[i] - center.y());
    positions_.z[i] = center.z() + s * (X.z[i] - center.z());
  }
  node_energy_valid_ = false;
  network_.compute_spring_forces(positions_, spring_forces_);
  if (wall_) evaluate_wall_forces();
  refresh_accelerations();
}

void LatticeSpringSolver::set_uniform_velocity(const Eigen::Vector3d& v) {
  std::fill(velocities_.x.begin(), velocities_.x.end(), v.x());
  std::fill(velocities_.y.begin(), velocities_.y.end(), v.y());
  std::fill(velocities_.z.begin(), velocities_.z.end(), v.z());
  if (wall_) {
    evaluate_wall_forces();
    refresh_accelerations();
  }
}

void LatticeSpringSolver::set_wall(const WallForce& wall, double omega_max_springs,
                                   bool adaptive_substeps) {
  LBMLSM_CHECK(std::isfinite(omega_max_springs) && omega_max_springs >= 0.0,
               "lattice spring solver: omega_max = " << omega_max_springs);
  wall_ = wall;
  omega_springs_ = omega_max_springs;
  adaptive_ = adaptive_substeps;
  base_substeps_ = substeps_;
  wall_force_x_.assign(network_.node_count(), 0.0);
  plane_near_.assign(network_.plane_count(), 0);
  plane_min_x_.assign(network_.plane_count(), 0.0);
  evaluate_wall_forces();
  refresh_accelerations();
}

void LatticeSpringSolver::restore_wall_forces(const std::vector<double>& wall_forces,
                                              long long coupling_steps) {
  LBMLSM_CHECK(wall_ && wall_forces.size() == network_.node_count() && coupling_steps >= 0,
               "lattice spring solver: restored " << wall_forces.size() << " wall forces ("
                                                  << (wall_ ? "" : "the scene has no wall, ")
                                                  << network_.node_count() << " nodes)");
  wall_force_x_ = wall_forces;
  coupling_steps_ = coupling_steps;
  refresh_accelerations();
}

void LatticeSpringSolver::evaluate_wall_forces() {
  // At a set state there is no half-step velocity: the switch of Eq. (19) reads v itself.
  const std::size_t n = network_.node_count();
  for (std::size_t i = 0; i < n; ++i)
    wall_force_x_[i] =
        wall_->force(positions_.x[i], velocities_.x[i], spring_forces_.x[i] + external_forces_.x[i],
                     network_.node_mass() / time_step_);
  for (std::size_t q = 0; q < network_.plane_count(); ++q) {
    double m = std::numeric_limits<double>::infinity();
    for (std::size_t i = network_.plane_begin(q); i < network_.plane_begin(q + 1); ++i)
      m = std::min(m, positions_.x[i]);
    plane_min_x_[q] = m;
  }
}

void LatticeSpringSolver::mark_planes_near_wall() {
  const double reach = wall_->cutoff() + kWallReach;  // +inf for an uncut tail: every plane
  for (std::size_t q = 0; q < plane_near_.size(); ++q)
    plane_near_[q] = plane_min_x_[q] < reach ? 1 : 0;
}

double LatticeSpringSolver::omega_squared_with_wall(double curvature) const {
  // Weyl: λ_max(K/M + diag(κ_i)/M) ≤ λ_max(K/M) + max κ_i/M (a negative κ, in the attractive
  // tail, only lowers the frequencies).
  return omega_springs_ * omega_springs_ + std::max(curvature, 0.0) / network_.node_mass();
}

int LatticeSpringSolver::adaptive_wall_substeps() const {
  // The deepest approach within this coupling step: each near node is assumed to move towards
  // the wall twice as far as its current velocity and acceleration would carry it in Δt_c
  // (δ = 2 (v⁻Δt_c + ½ a⁻Δt_c²), v⁻ = max(−v_x, 0)); an ADHESIVE node is not assumed to halve
  // its distance to the wall (its U'' grows like d⁻¹⁴). The guard after the step checks the
  // outcome, so the margin only has to make a failure rare, not impossible.
  const double dtc = coupling_time_step_;
  const WallForce& w = *wall_;
  double kappa = 0.0;
  for (std::size_t q = 0; q < plane_near_.size(); ++q) {
    if (!plane_near_[q]) continue;
    for (std::size_t i = network_.plane_begin(q); i < network_.plane_begin(q + 1); ++i) {
      const double x = positions_.x[i];
      // a_x with this coupling step's external force (accelerations_ still holds the last's).
      const double ax =
          (spring_forces_.x[i] + external_forces_.x[i] + wall_force_x_[i]) / network_.node_mass();
      const double delta = 2.0 * (std::max(-velocities_.x[i], 0.0) * dtc +
                                  0.5 * std::max(-ax, 0.0) * dtc * dtc);
      double deepest = x - delta;
      if (w.kind() == WallForce::Kind::kAdhesive)
        deepest = std::max(deepest, w.position() + 0.5 * (x - w.position()));
      kappa = std::max(kappa, w.curvature(deepest));
    }
  }
  const double omega = std::sqrt(omega_squared_with_wall(kappa));
  if (!std::isfinite(omega)) {
    check_wall_guard();  // a node at or behind an ADHESIVE wall, or a non-finite state
    LBMLSM_CHECK(false, "lattice spring solver: wall stiffness not finite at t = "
                            << time() << " (" << wall_->describe() << ")");
  }
  return std::max(base_substeps_, choose_substeps(omega, dtc, kTargetOmegaDt));
}

void LatticeSpringSolver::check_wall_guard() const {
  const WallForce& w = *wall_;
  const std::size_t planes = plane_near_.size();
  const auto fail = [&](std::size_t i, const std::string& what, int use) {
    std::ostringstream s;
    s << "lattice spring solver: node " << i << " at r = (" << positions_.x[i] << ", "
      << positions_.y[i] << ", " << positions_.z[i] << "), r_x - r_x,w = "
      << positions_.x[i] - w.position() << ", v_x = " << velocities_.x[i] << ", " << what
      << " at t = " << time() << " (" << w.describe() << "), with " << substeps_
      << " LSM substeps of dt = " << time_step_ << "; use shell { substeps: " << use
      << " } or more (what this state needs; a deeper contact needs more)"
      << (adaptive_ ? " (the automatic choice fell short)"
                    : ", or substeps: 0 to choose them per coupling step from the wall's U''");
    throw Error(s.str());
  };
  for (std::size_t q = 0; q < planes; ++q) {
    if (!plane_near_[q]) {
      // Not evaluated this step: its nodes must still be out of the wall's range.
      if (!(plane_min_x_[q] >= w.cutoff())) {
        for (std::size_t i = network_.plane_begin(q); i < network_.plane_begin(q + 1); ++i)
          if (!(positions_.x[i] >= w.cutoff()))
            fail(i, "moved more than " + std::to_string(kWallReach) +
                        " dx in one coupling step into the wall's range (cutoff) without its force",
                 2 * substeps_);
      }
      continue;
    }
    for (std::size_t i = network_.plane_begin(q); i < network_.plane_begin(q + 1); ++i) {
      const double x = positions_.x[i];
      if (!std::isfinite(x) || !std::isfinite(velocities_.x[i]) || !std::isfinite(wall_force_x_[i]))
        fail(i, "has a non-finite position, velocity or wall force (the solid blew up)",
             4 * substeps_);
      if (w.kind() == WallForce::Kind::kAdhesive && !(x > w.position()))
        fail(i, "crossed the wall (r_x <= r_x,w)", 4 * substeps_);
      const double omega = std::sqrt(omega_squared_with_wall(w.curvature(x)));
      if (!(omega * time_step_ < kVerletLimit))
        fail(i, "is so deep in the wall that omega dt = sqrt(omega_springs^2 + U''/M) dt = " +
                    std::to_string(omega * time_step_) + " >= 2 (velocity Verlet is unstable; " +
                    "omega_springs = " + std::to_string(omega_springs_) +
                    ", U'' = " + std::to_string(w.curvature(x)) + ")",
             choose_substeps(omega, coupling_time_step_, kTargetOmegaDt));
    }
  }
}

void LatticeSpringSolver::set_gathered_nodes(std::vector<std::int64_t> ids) {
  gathered_plane_first_ = network_.plane_ranges(ids);  // checks them
  gathered_ = std::move(ids);
}

void LatticeSpringSolver::advance(bool elastic_energy, double* gathered_positions,
                                  double* gathered_velocities) {
  // The external force of this coupling step replaces the previous one in a(t) before the first
  // half kick; it then stays constant over the substeps (paper Fig. 2: fluid forces are an input
  // of each LSM update). Eq. (11), fused with the force pass (SpringNetwork::velocity_verlet).
  check_external_forces();
  LBMLSM_CHECK((gathered_positions == nullptr) == (gathered_velocities == nullptr),
               "lattice spring solver: gather positions and velocities, or neither");
  StepOutputs outputs;
  outputs.node_energy = elastic_energy ? &node_energy_ : nullptr;
  if (elastic_energy) {  // with the observables' first sums (observables())
    const std::size_t blocks = (network_.node_count() + detail::kSumBlock - 1) / detail::kSumBlock;
    block_sums_.resize(8 * blocks);  // no-op (no allocation) once sized
    block_done_.resize(blocks);
    outputs.node_block_sums = block_sums_.data();
    outputs.block_done = block_done_.data();
    outputs.sum_block = detail::kSumBlock;
  }
  if (gathered_positions != nullptr && !gathered_.empty()) {
    outputs.gather_ids = gathered_.data();
    outputs.gather_plane_first = gathered_plane_first_.data();
    outputs.gather_positions = gathered_positions;
    outputs.gather_velocities = gathered_velocities;
  }
  node_energy_valid_ = false;  // the positions move; valid again below if computed with them
  // The plane sweep does not store a(t) (accelerations() computes it when asked): 3 doubles
  // per node less to write per coupling step; the unfused path keeps it in its loops.
  const bool sweep = network_.plane_sweep();
  NodeArrays* keep_accelerations = sweep ? nullptr : &accelerations_;
  accelerations_valid_ = !sweep;
  if (!wall_) {
    network_.velocity_verlet(positions_, velocities_, keep_accelerations, spring_forces_,
                             external_forces_, time_step_, substeps_, nullptr, &outputs);
    lsm_steps_ += substeps_;
    ++coupling_steps_;
    node_energy_valid_ = elastic_energy;
    return;
  }
  mark_planes_near_wall();
  if (adaptive_) {
    substeps_ = adaptive_wall_substeps();
    time_step_ = coupling_time_step_ / substeps_;
  }
  WallSweep wall_sweep;
  wall_sweep.wall = &*wall_;
  wall_sweep.force_x = wall_force_x_.data();
  wall_sweep.plane_near = plane_near_.data();
  wall_sweep.plane_min_x = plane_min_x_.data();
  network_.velocity_verlet(positions_, velocities_, keep_accelerations, spring_forces_,
                             external_forces_, time_step_, substeps_, &wall_sweep, &outputs);
  lsm_steps_ += substeps_;
  ++coupling_steps_;
  check_wall_guard();
  node_energy_valid_ = elastic_energy;
}

double LatticeSpringSolver::kinetic_energy() const {
  const double half_m = 0.5 * network_.node_mass();
  return half_m * detail::deterministic_sum(network_.node_count(), [&](std::size_t i) {
           return velocities_.x[i] * velocities_.x[i] + velocities_.y[i] * velocities_.y[i] +
                  velocities_.z[i] * velocities_.z[i];
         });
}

double LatticeSpringSolver::elastic_energy() const {
  return node_energy_valid_ ? network_.sum_node_energies(node_energy_)
                            : network_.elastic_energy(positions_);
}

SolidObservables LatticeSpringSolver::observables(const Eigen::Vector3d& reference_center) const {
  const std::size_t n = network_.node_count();
  const NodeArrays& X = network_.reference_positions();
  // Pass 1: centre of mass (equal masses), mean velocity, Σ v², and with the node energies of
  // the last advance(true) also Eq. (8)'s sum (each sum has the blocks and the order of its own
  // pass: the same bits as kinetic_energy()/elastic_energy(), one pass over the nodes less).
  const bool energies = node_energy_valid_;
  const double* e = node_energy_.data();
  const auto term = [&](std::size_t i, std::array<double, 8>& a) {
    a[0] += positions_.x[i];
    a[1] += positions_.y[i];
    a[2] += positions_.z[i];
    a[3] += velocities_.x[i];
    a[4] += velocities_.y[i];
    a[5] += velocities_.z[i];
    a[6] += velocities_.x[i] * velocities_.x[i] + velocities_.y[i] * velocities_.y[i] +
            velocities_.z[i] * velocities_.z[i];
    if (energies) a[7] += e[i];
  };
  // After advance(true) the sweep has formed these block sums from the nodes it had just
  // updated (StepOutputs::node_block_sums, the same terms in the same order); only the blocks
  // two threads shared (one per thread boundary) are formed here, and all are combined in block
  // order as deterministic_sums() does: the same bits without reading the state again.
  // (Without the plane sweep none is formed: the parallel pass then.)
  std::array<double, 8> first{};
  const bool swept = energies && block_sums_.size() == 8 * block_done_.size() &&
                     std::find(block_done_.begin(), block_done_.end(), 1) != block_done_.end();
  if (swept) {
    for (std::size_t b = 0; b < block_done_.size(); ++b) {
      std::array<double, 8> p;
      if (block_done_[b]) {
        std::copy(block_sums_.begin() + 8 * b, block_sums_.begin() + 8 * b + 8, p.begin());
      } else {
        p = detail::block_sums<8>(b, n, term);
      }
      for (std::size_t c = 0; c < 8; ++c) first[c] += p[c];
    }
  } else {
    first = detail::deterministic_sums<8>(n, term);
  }
  const double inv_n = 1.0 / static_cast<double>(n);
  SolidObservables obs;
  obs.center_of_mass = Eigen::Vector3d(first[0], first[1], first[2]) * inv_n;
  obs.mean_velocity = Eigen::Vector3d(first[3], first[4], first[5]) * inv_n;
  obs.kinetic_energy = 0.5 * network_.node_mass() * first[6];
  // Pass 2: mean radial displacement about the current centre of mass c (so a rigid translation
  // of the shell does not register as breathing), relative to the reference radius about C
  // (|X_i − C|, computed once per C: the reference positions never change).
  const Eigen::Vector3d c = obs.center_of_mass;
  const Eigen::Vector3d& C = reference_center;
  const double cx = c.x(), cy = c.y(), cz = c.z(), rx = C.x(), ry = C.y(), rz = C.z();
  if (reference_radius_.size() != n || !(reference_radius_center_ == C)) {
    reference_radius_.resize(n);
    double* r0 = reference_radius_.data();
    const double* qx = X.x.data();
    const double* qy = X.y.data();
    const double* qz = X.z.data();
#pragma omp simd
    for (std::size_t i = 0; i < n; ++i) {
      r0[i] = std::sqrt((qx[i] - rx) * (qx[i] - rx) + (qy[i] - ry) * (qy[i] - ry) +
                        (qz[i] - rz) * (qz[i] - rz));
    }
    reference_radius_center_ = C;
  }
  // (Vectorised over chunks of nodes, summed in node order: the bits of the per-node sum; the
  // lambda captures by value so that the pointers are not reloaded after each store.)
  const double* px = positions_.x.data();
  const double* py = positions_.y.data();
  const double* pz = positions_.z.data();
  const double* r0 = reference_radius_.data();
  obs.mean_radial_displacement =
      inv_n * detail::deterministic_sum_chunked(n, [=](std::size_t i0, std::size_t len, double* t) {
#pragma omp simd
        for (std::size_t l = 0; l < len; ++l) {
          const std::size_t i = i0 + l;
          const double r = std::sqrt((px[i] - cx) * (px[i] - cx) + (py[i] - cy) * (py[i] - cy) +
                                     (pz[i] - cz) * (pz[i] - cz));
          t[l] = r - r0[i];
        }
      });
  obs.elastic_energy = energies ? first[7] : network_.elastic_energy(positions_);
  obs.substeps = substeps_;
  if (wall_) {
    // Only the near planes can hold nodes the wall acts on (force and W are 0 elsewhere);
    // serial loops in node order: the sums do not depend on the thread count.
    const WallForce& w = *wall_;
    for (std::size_t q = 0; q < network_.plane_count(); ++q) {
      if (!(plane_min_x_[q] < w.cutoff())) continue;
      for (std::size_t i = network_.plane_begin(q); i < network_.plane_begin(q + 1); ++i) {
        const double x = positions_.x[i];
        if (w.in_contact(x)) ++obs.contact_nodes;
        obs.wall_force += wall_force_x_[i];
        obs.wall_energy += w.energy(x);
      }
    }
  }
  return obs;
}

}  // namespace lbmlsm::solid
