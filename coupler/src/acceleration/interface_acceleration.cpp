#include "lbmlsm/acceleration/interface_acceleration.hpp"

#include <cmath>
#include <limits>

#include "lbmlsm/acceleration/aitken_acceleration.hpp"
#include "lbmlsm/acceleration/iqn_ils_acceleration.hpp"
#include "lbmlsm/common/check.hpp"

namespace lbmlsm::acceleration {

InterfaceAcceleration::~InterfaceAcceleration() = default;

double relative_residual(const double* input, const double* output, std::size_t n) {
  double residual = 0, size = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = output[i] - input[i];
    residual += r * r;
    size += output[i] * output[i];
  }
  if (residual == 0) return 0.0;
  if (size == 0) return std::numeric_limits<double>::infinity();
  return std::sqrt(residual / size);
}

std::unique_ptr<InterfaceAcceleration> make_acceleration(const proto::ImplicitCoupling& settings) {
  switch (settings.acceleration()) {
    case proto::ImplicitCoupling::AITKEN:
      return std::make_unique<AitkenAcceleration>(settings.initial_relaxation());
    case proto::ImplicitCoupling::IQN_ILS:
      return std::make_unique<IqnIlsAcceleration>(settings.initial_relaxation(), settings.reuse());
  }
  throw Error("coupling.implicit.acceleration = " + std::to_string(static_cast<int>(settings.acceleration())) +
              " is not implemented by the coupler (AITKEN, IQN_ILS)");
}

}  // namespace lbmlsm::acceleration
