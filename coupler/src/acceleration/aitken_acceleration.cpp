#include "lbmlsm/acceleration/aitken_acceleration.hpp"

#include <algorithm>
#include <cmath>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm::acceleration {

AitkenAcceleration::AitkenAcceleration(double initial_relaxation)
    : initial_relaxation_(initial_relaxation), omega_(initial_relaxation) {
  LBMLSM_CHECK(initial_relaxation > 0 && initial_relaxation <= 1,
               "Aitken acceleration: initial relaxation " << initial_relaxation << " outside (0, 1]");
}

void AitkenAcceleration::next_input(int iteration, const double* input, const double* output, double* next,
                                    std::size_t n) {
  if (iteration == 0) {
    // A new step starts from the last step's factor, capped by ω_init (as preCICE does): a
    // factor that grew on an easy step is not trusted blindly on the next one.
    omega_ = std::copysign(std::min(initial_relaxation_, std::abs(omega_)), omega_);
    residual_.assign(n, 0.0);
    for (std::size_t i = 0; i < n; ++i) residual_[i] = output[i] - input[i];
  } else {
    LBMLSM_ASSERT(residual_.size() == n);
    double numerator = 0, denominator = 0;  // r_{k−1}·Δr, |Δr|², in index order
    for (std::size_t i = 0; i < n; ++i) {
      const double r = output[i] - input[i];
      const double delta = r - residual_[i];
      numerator += residual_[i] * delta;
      denominator += delta * delta;
      residual_[i] = r;
    }
    // Δr = 0 means the last relaxation did not change the residual at all: keep ω.
    if (denominator > 0) omega_ = -omega_ * numerator / denominator;
  }
  for (std::size_t i = 0; i < n; ++i) next[i] = input[i] + omega_ * residual_[i];
}

void AitkenAcceleration::restore_state(const std::vector<double>& state) {
  LBMLSM_CHECK(state.size() == 1 && std::isfinite(state[0]),
               "Aitken acceleration: a saved state of " << state.size() << " values, expected 1 (the factor)");
  omega_ = state[0];
}

}  // namespace lbmlsm::acceleration
