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

bool FluidGuards::check_due(std::int64_t step, bool full) const {
  const int every = warned_ ? std::min(check_every_, kCheckEveryAfterWarning) : check_every_;
  return full || step % every == 0;
}

std::string FluidGuards::after_step(std::int64_t step, const CouplingStepReport& report, bool full,
                                    const FluidMoments* moments) {
  // CouplingStepReport: M(after step) − M(before prepare_step) = created − destroyed + bounce-back.
  balance_ += report.created_total.mass - report.destroyed_total.mass + report.bounce_back_mass;
  ++steps_since_check_;
  if (!check_due(step, full)) return "";
  return check(step, true, moments);
}

std::string FluidGuards::diagnose(std::int64_t step, const std::string& error) {
  try {
    check(step, false);
  } catch (const Error& e) {
    return std::string(e.what()) + " (the step then failed: " + error + ")";
  }
  return error;
}

std::string FluidGuards::check(std::int64_t step, bool mass_balance, const FluidMoments* moments) {
  // One pass over the fluid nodes (or the caller's reading of this state), in fixed blocks.
  constexpr Index kBlock = FluidMoments::kBlock;
  const Index blocks = (lattice_.grid().size() + kBlock - 1) / kBlock;
  const FluidMoments all = moments != nullptr ? *moments : lattice_.fluid_moments();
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
    reading_.mass_tolerance = std::numeric_limits<double>::epsilon() * all.abs_mass *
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
