#include "lbmlsm/fluid/fluid_guards.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/common/stability_limits.hpp"

namespace lbmlsm::fluid {

namespace {

/// Per block of nodes: mass, Σ|ρ| (round-off scale), max |u|², min ρ and where; the first
/// non-finite node.
struct BlockReading {
  double mass = 0.0, scale = 0.0;
  double max_u2 = -1.0;
  Index max_u2_node = -1;
  double min_density = std::numeric_limits<double>::infinity();
  Index min_density_node = -1;
  Index non_finite_node = -1;
};

std::string number(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

// What to change when the fluid goes unstable or too fast (docs/stability.md).
constexpr const char* kRemedy =
    "lower the speeds the fluid meets (shell.initial_velocity, fluid.initial_velocity, "
    "shell.prescribed, fluid.initial_density_perturbation, a stiffer/faster shell: "
    "shell.young_modulus / shell.density) or raise fluid.shear_viscosity and "
    "fluid.bulk_viscosity (lambda, lambda_B further from -2)";

}  // namespace

FluidGuards::FluidGuards(const FluidLattice& lattice, int check_every)
    : lattice_(lattice), check_every_(check_every) {
  LBMLSM_CHECK(check_every >= 1, "FluidGuards: check_every = " << check_every << " must be >= 1");
}

std::string FluidGuards::where(Index node) const {
  const auto c = lattice_.grid().coordinates(node);
  const Eigen::Vector3d p = lattice_.grid().position(node);
  std::ostringstream s;
  s << "lattice node " << node << " (i, j, k) = (" << c[0] << ", " << c[1] << ", " << c[2]
    << "), position (" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return s.str();
}

void FluidGuards::reset(std::int64_t step) {
  balance_ = 0.0;
  steps_since_check_ = 0;
  reference_mass_ = std::numeric_limits<double>::quiet_NaN();  // no balance for this check
  check(step);
}

std::string FluidGuards::after_step(std::int64_t step, const CouplingStepReport& report, bool full) {
  // CouplingStepReport: M(after step) − M(before prepare_step) = created − destroyed + bounce-back.
  balance_ += report.created_total.mass - report.destroyed_total.mass + report.bounce_back_mass;
  ++steps_since_check_;
  const int every = warned_ ? std::min(check_every_, kCheckEveryAfterWarning) : check_every_;
  if (!full && step % every != 0) return "";
  return check(step);
}

std::string FluidGuards::diagnose(std::int64_t step, const std::string& error) {
  try {
    check(step, false);
  } catch (const Error& e) {
    return std::string(e.what()) + " (the step then failed: " + error + ")";
  }
  return error;
}

std::string FluidGuards::check(std::int64_t step, bool mass_balance) {
  constexpr Index kBlock = 4096;
  const Index size = lattice_.grid().size();
  const auto& types = lattice_.node_types();
  const Index blocks = (size + kBlock - 1) / kBlock;
  std::vector<BlockReading> partial(static_cast<std::size_t>(blocks));
#pragma omp parallel for schedule(static)
  for (Index b = 0; b < blocks; ++b) {
    BlockReading r;
    double f[19];
    const Index begin = b * kBlock, end = std::min(size, begin + kBlock);
    for (Index node = begin; node < end; ++node) {
      if (types[static_cast<std::size_t>(node)] != NodeType::FLUID) continue;
      lattice_.get_distributions(node, f);
      double rho = 0, jx = 0, jy = 0, jz = 0;
      for (int i = 0; i < 19; ++i) {
        rho += f[i];
        jx += f[i] * D3Q19::e[i][0];
        jy += f[i] * D3Q19::e[i][1];
        jz += f[i] * D3Q19::e[i][2];
      }
      const double j2 = jx * jx + jy * jy + jz * jz;
      if (!std::isfinite(rho) || !std::isfinite(j2)) {
        if (r.non_finite_node < 0) r.non_finite_node = node;
        continue;
      }
      r.mass += rho;
      r.scale += std::abs(rho);
      if (rho < r.min_density) r.min_density = rho, r.min_density_node = node;
      const double u2 = rho > 0 ? j2 / (rho * rho) : 0.0;
      if (u2 > r.max_u2) r.max_u2 = u2, r.max_u2_node = node;
    }
    partial[static_cast<std::size_t>(b)] = r;
  }
  // Combined in block order (strict comparisons keep the lowest node on ties).
  BlockReading all;
  for (const auto& r : partial) {
    all.mass += r.mass;
    all.scale += r.scale;
    if (r.max_u2 > all.max_u2) all.max_u2 = r.max_u2, all.max_u2_node = r.max_u2_node;
    if (r.min_density < all.min_density) all.min_density = r.min_density, all.min_density_node = r.min_density_node;
    if (all.non_finite_node < 0) all.non_finite_node = r.non_finite_node;
  }
  reading_.step = step;
  reading_.mass = all.mass;
  reading_.min_density = all.min_density;
  reading_.min_density_node = all.min_density_node;
  reading_.max_mach = all.max_u2 >= 0 ? std::sqrt(all.max_u2) / limits::kFluidSoundSpeed : 0.0;
  reading_.max_mach_node = all.max_u2_node;

  if (all.non_finite_node >= 0) {
    const Index node = all.non_finite_node;
    std::ostringstream s;
    s << "fluid guard: non-finite density or momentum (NaN/Inf) at " << where(node) << " at step "
      << step << ": the fluid is numerically unstable (the last check, "
      << steps_since_check_ << " steps earlier, was finite); " << kRemedy;
    throw Error(s.str());
  }
  if (all.min_density_node >= 0 && all.min_density <= 0) {
    std::ostringstream s;
    s << "fluid guard: negative density rho = " << number(all.min_density) << " (rho_0 = "
      << lattice_.reference_density() << ") at " << where(all.min_density_node) << " at step "
      << step << ": the fluid has left the weakly compressible range of the LBM (Eq. 2 needs "
      << "rho > 0); " << kRemedy;
    throw Error(s.str());
  }
  if (reading_.max_mach > limits::kMachStop) {
    std::ostringstream s;
    s << "fluid guard: Mach number " << number(reading_.max_mach) << " (|u| = "
      << number(reading_.max_mach * limits::kFluidSoundSpeed) << ", c_f = 1/sqrt(3)) at "
      << where(reading_.max_mach_node) << " at step " << step << " exceeds the stop limit Mach "
      << limits::kMachStop << ": past it the second-order equilibrium (Eq. 4) is no longer a "
      << "Navier-Stokes fluid (error ~Ma^2 = " << number(100 * reading_.max_mach * reading_.max_mach)
      << " %) and the collision loses linear stability (docs/stability.md); " << kRemedy;
    throw Error(s.str());
  }
  // Mass balance since the last check. Round-off bound: (a) the two blocked sums (this check
  // and the last), each within (kBlock + blocks) ε Σ|ρ| (the worst case of a serial sum of
  // kBlock terms, then of the block sums); (b) each step's collision, stream and bounce-back,
  // a few ulps of each of the 19 populations: 64 ε Σ|ρ| per step covers it with margin.
  if (!mass_balance) return "";
  if (std::isfinite(reference_mass_)) {
    reading_.expected_mass = reference_mass_ + balance_;
    const double sums = 2.0 * static_cast<double>(kBlock + blocks);
    reading_.mass_tolerance = std::numeric_limits<double>::epsilon() * all.scale *
                              (sums + 64.0 * static_cast<double>(steps_since_check_));
    const double drift = all.mass - reading_.expected_mass;
    if (!(std::abs(drift) <= reading_.mass_tolerance)) {
      std::ostringstream s;
      s.precision(15);
      s << "fluid guard: fluid mass drift at step " << step << ": M = " << all.mass
        << ", but the balance of the last " << steps_since_check_ << " steps (created - destroyed "
        << "nodes + bounce-back mass, Eq. 12) gives " << reading_.expected_mass << "; difference "
        << drift << " exceeds the round-off bound " << reading_.mass_tolerance
        << ". Mass is not conserved: a defect of the fluid solver or of its input (check the "
        << "interface positions the solid sends; cross-check with fluid.kernel = REFERENCE)";
      throw Error(s.str());
    }
  } else {
    reading_.expected_mass = all.mass;
    reading_.mass_tolerance = 0.0;
  }
  reference_mass_ = all.mass;
  balance_ = 0.0;
  steps_since_check_ = 0;
  if (!warned_ && reading_.max_mach > limits::kMachWarn) {
    warned_ = true;
    std::ostringstream s;
    s << "fluid guard: warning: Mach number " << number(reading_.max_mach) << " at "
      << where(reading_.max_mach_node) << " at step " << step << " exceeds Mach "
      << limits::kMachWarn << ": compressibility errors ~Ma^2 = "
      << number(100 * reading_.max_mach * reading_.max_mach)
      << " % (the run continues; it stops past Mach " << limits::kMachStop << "; warned once)";
    return s.str();
  }
  return "";
}

}  // namespace lbmlsm::fluid
