#include "lbmlsm/common/check.hpp"

#include <cstdio>
#include <cstdlib>

namespace lbmlsm::detail {

void assertion_failed(const char* expression, const char* file, int line) {
  std::fprintf(stderr, "lbmlsm internal error: assertion '%s' failed at %s:%d\n", expression, file,
               line);
  std::abort();
}

}  // namespace lbmlsm::detail
