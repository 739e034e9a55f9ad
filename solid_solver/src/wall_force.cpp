#include "lbmlsm/solid/wall_force.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm::solid {

namespace {
const char* kind_name(WallForce::Kind kind) {
  return kind == WallForce::Kind::kHard ? "HARD" : "ADHESIVE";
}
}  // namespace

WallForce::WallForce(Kind kind, double position, double sigma, double epsilon, double cutoff)
    : kind_(kind), position_(position), sigma_(sigma), epsilon_(epsilon), cutoff_(cutoff) {
  LBMLSM_CHECK(std::isfinite(position), "wall.position = " << position << " must be finite");
  LBMLSM_CHECK(std::isfinite(sigma) && sigma > 0.0,
               "wall.sigma = " << sigma << " must be positive and finite (the wall's range)");
  LBMLSM_CHECK(std::isfinite(epsilon) && (kind == Kind::kHard ? epsilon > 0.0 : epsilon >= 0.0),
               "wall.epsilon = " << epsilon << " must be finite and "
                                 << (kind == Kind::kHard ? "> 0 (the amplitude of Eq. 18)"
                                                         : ">= 0 (the depth of Eq. 19)"));
  // r_{x,c}: the minimum of the Lennard-Jones U, where its force changes sign.
  contact_limit_ = kind == Kind::kHard ? cutoff : position + std::pow(2.0, 1.0 / 6.0) * sigma;
  const double floor = kind == Kind::kHard ? position : contact_limit_;
  LBMLSM_CHECK(!std::isnan(cutoff) && cutoff > floor && cutoff != -std::numeric_limits<double>::infinity(),
               "wall.cutoff = " << cutoff << " must exceed "
                                << (kind == Kind::kHard ? "wall.position = "
                                                        : "r_x,c = position + 2^(1/6) sigma = ")
                                << floor << " (" << kind_name(kind)
                                << (kind == Kind::kHard ? " wall: the force acts below the cutoff)"
                                                        : " wall: the cut may only remove the "
                                                          "attractive tail); +inf for no cut"));
  if (kind == Kind::kHard) {
    energy_shift_ = std::isfinite(cutoff) ? epsilon * sigma * std::exp(-(cutoff - position) / sigma)
                                          : 0.0;
  } else {
    energy_shift_ = -epsilon;  // U(r_{x,c}) = 4ε(1/4 − 1/2)
  }
}

double WallForce::energy(double rx) const {
  if (!(rx < contact_limit_)) return 0.0;  // HARD: contact_limit_ = cutoff
  const double d = rx - position_;
  if (kind_ == Kind::kHard) return epsilon_ * sigma_ * std::exp(-d / sigma_) - energy_shift_;
  const double s2 = (sigma_ / d) * (sigma_ / d);
  const double s6 = s2 * s2 * s2;
  return 4.0 * epsilon_ * s6 * (s6 - 1.0) - energy_shift_;
}

double WallForce::curvature(double rx) const {
  if (!(rx < cutoff_)) return 0.0;
  const double d = rx - position_;
  if (kind_ == Kind::kHard) return epsilon_ / sigma_ * std::exp(-d / sigma_);
  if (!(d > 0.0)) return std::numeric_limits<double>::infinity();
  const double s2 = (sigma_ / d) * (sigma_ / d);
  const double s6 = s2 * s2 * s2;
  return 4.0 * epsilon_ / (d * d) * s6 * (156.0 * s6 - 42.0);
}

std::string WallForce::describe() const {
  std::ostringstream s;
  s << kind_name(kind_) << " wall at r_x,w = " << position_ << " (sigma = " << sigma_
    << ", epsilon = " << epsilon_ << ", cutoff = " << cutoff_ << ")";
  return s.str();
}

}  // namespace lbmlsm::solid
