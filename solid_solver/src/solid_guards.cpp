#include "lbmlsm/solid/solid_guards.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/common/stability_limits.hpp"
#include "spring_network_detail.hpp"

namespace lbmlsm::solid {

namespace {

constexpr std::size_t kBlock = 2048;

/// Per block of nodes: the largest strain and its spring, the first non-finite node, Σ½Mv²
/// and the fastest node.
struct BlockReading {
  double max_strain = -1.0;
  std::int64_t strain_node = -1, strain_neighbour = -1;
  std::int64_t non_finite_node = -1;
  double kinetic = 0.0, elastic = 0.0;
  double max_v2 = -1.0;
  std::int64_t fastest_node = -1;
};

std::string node_text(const LatticeSpringSolver& solver, std::int64_t node) {
  const auto i = static_cast<std::size_t>(node);
  const NodeArrays& X = solver.network().reference_positions();
  const NodeArrays& x = solver.positions();
  std::ostringstream s;
  s << "LSM node " << node << " (reference position (" << X.x[i] << ", " << X.y[i] << ", " << X.z[i]
    << "), now (" << x.x[i] << ", " << x.y[i] << ", " << x.z[i] << "))";
  return s.str();
}

}  // namespace

SolidGuards::SolidGuards(const LatticeSpringSolver& solver, std::vector<std::int64_t> force_nodes,
                         int check_every)
    : solver_(solver), force_nodes_(std::move(force_nodes)), check_every_(check_every) {
  LBMLSM_CHECK(check_every >= 1, "SolidGuards: check_every = " << check_every << " must be >= 1");
}

double SolidGuards::force_dot_positions() const {
  const NodeArrays& x = solver_.positions();
  const NodeArrays& f = solver_.external_forces();
  double dot = 0.0;
  for (const auto id : force_nodes_) {
    const auto i = static_cast<std::size_t>(id);
    dot += f.x[i] * x.x[i] + f.y[i] * x.y[i] + f.z[i] * x.z[i];
  }
  return dot;
}

void SolidGuards::reset(std::int64_t step) {
  energy_input_ = std::numeric_limits<double>::quiet_NaN();  // set from this check's energy
  step_work_ = 0.0;
  force_dot_start_ = force_dot_positions();
  check(step);
}

void SolidGuards::add_work(double work) { step_work_ += work; }

void SolidGuards::load_forces(std::int64_t step, const double* forces, NodeArrays& external) {
  const NodeArrays& x = solver_.positions();
  const NodeArrays& v = solver_.velocities();
  const std::size_t m = force_nodes_.size();
  // The copy, the per-node F·x terms and the speed check in parallel over fixed blocks; the two
  // F·x sums then serially over the kept terms, in node order: the bits of the serial loop
  // (each term is the same expression, added to the sum as one value), for any thread count.
  // The copy is memory-bound (the state is out of cache after the fluid's step), so it gains
  // from the second core.
  terms_old_.resize(m);  // no-op (no allocation) once sized
  terms_new_.resize(m);
  double* __restrict t_old = terms_old_.data();
  double* __restrict t_new = terms_new_.data();
  const std::int64_t* ids = force_nodes_.data();
  const std::size_t blocks = (m + kBlock - 1) / kBlock;
  speeds_.resize(blocks);
  BlockSpeed* speed = speeds_.data();
#pragma omp parallel for schedule(static) if (m >= SpringNetwork::kMinParallelNodes)
  for (std::size_t b = 0; b < blocks; ++b) {
    BlockSpeed r;
    const std::size_t end = std::min(m, (b + 1) * kBlock);
    for (std::size_t k = b * kBlock; k < end; ++k) {
      const auto i = static_cast<std::size_t>(ids[k]);
      const double fx = forces[3 * k], fy = forces[3 * k + 1], fz = forces[3 * k + 2];
      t_old[k] = external.x[i] * x.x[i] + external.y[i] * x.y[i] + external.z[i] * x.z[i];
      t_new[k] = fx * x.x[i] + fy * x.y[i] + fz * x.z[i];
      external.x[i] = fx, external.y[i] = fy, external.z[i] = fz;
      const double v2 = v.x[i] * v.x[i] + v.y[i] * v.y[i] + v.z[i] * v.z[i];
      if (v2 > r.max_v2) r.max_v2 = v2, r.fastest = k;
      r.finite = r.finite && std::isfinite(v2);
    }
    speed[b] = r;
  }
  double dot_old = 0.0, dot_new = 0.0, max_v2 = 0.0;
  for (std::size_t k = 0; k < m; ++k) dot_old += t_old[k], dot_new += t_new[k];
  std::size_t fastest = 0;
  bool finite = true;
  for (std::size_t b = 0; b < blocks; ++b) {  // block order: the serial scan's first maximum
    if (speed[b].max_v2 > max_v2) max_v2 = speed[b].max_v2, fastest = speed[b].fastest;
    finite = finite && speed[b].finite;
  }
  // The work of the previous step: Σ F·x at its end (dot_old) minus at its start.
  const double work = dot_old - force_dot_start_ + step_work_;
  step_work_ = 0.0;
  if (work > 0) energy_input_ += work;
  force_dot_start_ = dot_new;
  if (!finite || !std::isfinite(dot_old)) {
    check(step - 1);  // names the non-finite node
    return;
  }
  const double mach = std::sqrt(max_v2) / limits::kFluidSoundSpeed;
  if (mach > limits::kMachStop) {
    std::ostringstream s;
    s << "solid guard: wall speed |v| = " << std::sqrt(max_v2) << " = Mach " << mach
      << " of the fluid (c_f = 1/sqrt(3)) at interface "
      << node_text(solver_, force_nodes_[fastest]) << " after step " << step - 1
      << " exceeds Mach " << limits::kMachStop
      << ": the fluid next to it cannot follow (docs/stability.md); for a light shell "
         "(rho_s/rho_f near 1 or below) this is the added-mass instability of explicit "
         "partitioned coupling: raise shell.density, or lower shell.initial_velocity, the "
         "initial strain or the wall speed";
    throw Error(s.str());
  }
}

void SolidGuards::after_step(std::int64_t step, bool full) {
  if (full || step % check_every_ == 0) check(step);
}

void SolidGuards::check(std::int64_t step) {
  const SpringNetwork& network = solver_.network();
  const NodeArrays& x = solver_.positions();
  const NodeArrays& v = solver_.velocities();
  const std::size_t n = network.node_count();
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  std::vector<BlockReading> partial(blocks);
  const double half_mass = 0.5 * network.node_mass();
  const double half_k = 0.5 * network.spring_constant();
#pragma omp parallel for schedule(static) if (n >= SpringNetwork::kMinParallelNodes)
  for (std::size_t b = 0; b < blocks; ++b) {
    BlockReading r;
    const std::size_t end = std::min(n, (b + 1) * kBlock);
    for (std::size_t i = b * kBlock; i < end; ++i) {
      const double v2 = v.x[i] * v.x[i] + v.y[i] * v.y[i] + v.z[i] * v.z[i];
      if (!std::isfinite(v2) || !std::isfinite(x.x[i] + x.y[i] + x.z[i])) {
        if (r.non_finite_node < 0) r.non_finite_node = static_cast<std::int64_t>(i);
        continue;
      }
      r.kinetic += half_mass * v2;
      if (v2 > r.max_v2) r.max_v2 = v2, r.fastest_node = static_cast<std::int64_t>(i);
      for (int s = 0; s < SpringNetwork::kSlots; s += 2) {  // each spring once (even slots)
        const std::int32_t j = network.neighbour(i, s);
        if (j == static_cast<std::int32_t>(i)) continue;
        const double dx = x.x[j] - x.x[i], dy = x.y[j] - x.y[i], dz = x.z[j] - x.z[i];
        const double rest = detail::kRestLength[static_cast<std::size_t>(s)];
        const double stretch = std::sqrt(dx * dx + dy * dy + dz * dz) - rest;
        r.elastic += half_k * stretch * stretch;  // Eq. (8), in the same pass
        const double strain = std::abs(stretch) / rest;
        if (strain > r.max_strain)
          r.max_strain = strain, r.strain_node = static_cast<std::int64_t>(i), r.strain_neighbour = j;
      }
    }
    partial[b] = r;
  }
  BlockReading all;  // combined in block order: deterministic for any thread count
  for (const auto& r : partial) {
    if (all.non_finite_node < 0) all.non_finite_node = r.non_finite_node;
    all.kinetic += r.kinetic;
    all.elastic += r.elastic;
    if (r.max_v2 > all.max_v2) all.max_v2 = r.max_v2, all.fastest_node = r.fastest_node;
    if (r.max_strain > all.max_strain)
      all.max_strain = r.max_strain, all.strain_node = r.strain_node, all.strain_neighbour = r.strain_neighbour;
  }
  if (all.non_finite_node >= 0) {
    std::ostringstream s;
    s << "solid guard: non-finite position or velocity (NaN/Inf) at "
      << node_text(solver_, all.non_finite_node) << " at step " << step
      << ": the shell is numerically unstable; raise shell.substeps or shell.density, or lower "
         "shell.young_modulus, the initial strain or velocity";
    throw Error(s.str());
  }
  reading_.step = step;
  reading_.max_strain = std::max(0.0, all.max_strain);
  reading_.strain_node = all.strain_node;
  reading_.strain_neighbour = all.strain_neighbour;
  reading_.fastest_node = all.fastest_node;
  reading_.energy = all.kinetic + all.elastic;
  if (!std::isfinite(energy_input_)) energy_input_ = reading_.energy;  // reset()
  // The work of the step just taken is added by the next load_forces(); counted here too.
  const double pending = force_dot_positions() - force_dot_start_ + step_work_;
  reading_.energy_input = energy_input_ + std::max(0.0, pending);

  if (reading_.max_strain > limits::kSpringStrainStop) {
    std::ostringstream s;
    s << "solid guard: spring strain |l - l0|/l0 = " << reading_.max_strain << " between "
      << node_text(solver_, all.strain_node) << " and LSM node " << all.strain_neighbour
      << " at step " << step << " exceeds " << limits::kSpringStrainStop
      << ": the Hookean spring network (Eq. 8) is a small-strain model of a linear-elastic "
         "solid, and past 50 % a {110} spring can be shorter than a {100} one, so the lattice "
         "can fold; lower shell.initial_radial_strain, shell.initial_velocity or the wall speed, "
         "or use a stiffer shell (shell.young_modulus)";
    throw Error(s.str());
  }
  const double floor = limits::kEnergyFloorPerNode * static_cast<double>(n);
  const double budget = limits::kEnergyGrowthFactor * reading_.energy_input + floor;
  if (!(reading_.energy <= budget)) {
    std::ostringstream s;
    s << "solid guard: the shell's energy (kinetic + elastic) " << reading_.energy << " at step "
      << step << " exceeds " << limits::kEnergyGrowthFactor << " x the energy put in, "
      << reading_.energy_input << " (initial energy + positive work of the external forces); the "
      << "fastest node is " << node_text(solver_, all.fastest_node) << " with |v| = "
      << std::sqrt(all.max_v2) << ": the coupled scheme is unstable (for a light shell, "
      << "rho_s/rho_f near 1 or below, the added-mass instability of explicit partitioned "
      << "coupling); raise shell.density or shell.substeps, or lower the speeds";
    throw Error(s.str());
  }
}

}  // namespace lbmlsm::solid
