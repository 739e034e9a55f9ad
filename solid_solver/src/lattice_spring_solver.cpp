#include "lbmlsm/solid/lattice_spring_solver.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

#include "deterministic_sum.hpp"
#include "lbmlsm/common/check.hpp"

namespace lbmlsm::solid {

namespace {
using Index = std::int64_t;  // signed loop index for OpenMP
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
  accelerations_.resize(n);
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

void LatticeSpringSolver::refresh_accelerations() {
  check_external_forces();
  const double inv_m = 1.0 / network_.node_mass();
  const Index n = static_cast<Index>(network_.node_count());
  const bool parallel = static_cast<std::size_t>(n) >= SpringNetwork::kMinParallelNodes;
#pragma omp parallel for schedule(static) if (parallel)
  for (Index i = 0; i < n; ++i) {
    accelerations_.x[i] = (spring_forces_.x[i] + external_forces_.x[i]) * inv_m;
    accelerations_.y[i] = (spring_forces_.y[i] + external_forces_.y[i]) * inv_m;
    accelerations_.z[i] = (spring_forces_.z[i] + external_forces_.z[i]) * inv_m;
  }
}

void LatticeSpringSolver::set_state(const NodeArrays& positions, const NodeArrays& velocities) {
  const std::size_t n = network_.node_count();
  LBMLSM_CHECK(positions.size() == n && velocities.size() == n,
               "lattice spring solver: state with "
                   << positions.size() << " positions and " << velocities.size()
                   << " velocities, network has " << n << " nodes");
  positions_ = positions;
  velocities_ = velocities;
  network_.compute_spring_forces(positions_, spring_forces_);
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
  network_.compute_spring_forces(positions_, spring_forces_);
  refresh_accelerations();
}

void LatticeSpringSolver::set_uniform_velocity(const Eigen::Vector3d& v) {
  std::fill(velocities_.x.begin(), velocities_.x.end(), v.x());
  std::fill(velocities_.y.begin(), velocities_.y.end(), v.y());
  std::fill(velocities_.z.begin(), velocities_.z.end(), v.z());
}

void LatticeSpringSolver::advance() {
  // The external force of this coupling step replaces the previous one in a(t) before the first
  // half kick; it then stays constant over the substeps (paper Fig. 2: fluid forces are an input
  // of each LSM update). Eq. (11), fused with the force pass (SpringNetwork::velocity_verlet).
  check_external_forces();
  network_.velocity_verlet(positions_, velocities_, accelerations_, spring_forces_,
                           external_forces_, time_step_, substeps_);
  lsm_steps_ += substeps_;
}

double LatticeSpringSolver::kinetic_energy() const {
  const double half_m = 0.5 * network_.node_mass();
  return half_m * detail::deterministic_sum(network_.node_count(), [&](std::size_t i) {
           return velocities_.x[i] * velocities_.x[i] + velocities_.y[i] * velocities_.y[i] +
                  velocities_.z[i] * velocities_.z[i];
         });
}

double LatticeSpringSolver::elastic_energy() const {
  return network_.elastic_energy(positions_);
}

SolidObservables LatticeSpringSolver::observables(const Eigen::Vector3d& reference_center) const {
  const std::size_t n = network_.node_count();
  const NodeArrays& X = network_.reference_positions();
  // Pass 1: centre of mass (equal masses), mean velocity, Σ v².
  const auto first = detail::deterministic_sums<7>(n, [&](std::size_t i, std::array<double, 7>& a) {
    a[0] += positions_.x[i];
    a[1] += positions_.y[i];
    a[2] += positions_.z[i];
    a[3] += velocities_.x[i];
    a[4] += velocities_.y[i];
    a[5] += velocities_.z[i];
    a[6] += velocities_.x[i] * velocities_.x[i] + velocities_.y[i] * velocities_.y[i] +
            velocities_.z[i] * velocities_.z[i];
  });
  const double inv_n = 1.0 / static_cast<double>(n);
  SolidObservables obs;
  obs.center_of_mass = Eigen::Vector3d(first[0], first[1], first[2]) * inv_n;
  obs.mean_velocity = Eigen::Vector3d(first[3], first[4], first[5]) * inv_n;
  obs.kinetic_energy = 0.5 * network_.node_mass() * first[6];
  // Pass 2: mean radial displacement about the current centre of mass c (so a rigid translation
  // of the shell does not register as breathing), relative to the reference radius about C.
  const Eigen::Vector3d c = obs.center_of_mass;
  const Eigen::Vector3d& C = reference_center;
  obs.mean_radial_displacement =
      inv_n * detail::deterministic_sum(n, [&](std::size_t i) {
        const double r = std::sqrt((positions_.x[i] - c.x()) * (positions_.x[i] - c.x()) +
                                   (positions_.y[i] - c.y()) * (positions_.y[i] - c.y()) +
                                   (positions_.z[i] - c.z()) * (positions_.z[i] - c.z()));
        const double r0 =
            std::sqrt((X.x[i] - C.x()) * (X.x[i] - C.x()) + (X.y[i] - C.y()) * (X.y[i] - C.y()) +
                      (X.z[i] - C.z()) * (X.z[i] - C.z()));
        return r - r0;
      });
  obs.elastic_energy = network_.elastic_energy(positions_);
  return obs;
}

}  // namespace lbmlsm::solid
