#include "lbmlsm/solid/node_arrays.hpp"

#include <algorithm>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm::solid {

void NodeArrays::resize(std::size_t n) {
  x.resize(n, 0.0);
  y.resize(n, 0.0);
  z.resize(n, 0.0);
}

std::size_t NodeArrays::size() const {
  // The three components are only ever resized together; a mismatch is a programming error.
  LBMLSM_ASSERT(x.size() == y.size() && y.size() == z.size());
  return x.size();
}

void NodeArrays::fill(double v) {
  std::fill(x.begin(), x.end(), v);
  std::fill(y.begin(), y.end(), v);
  std::fill(z.begin(), z.end(), v);
}

}  // namespace lbmlsm::solid
