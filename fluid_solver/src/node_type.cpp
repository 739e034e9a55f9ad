#include "lbmlsm/fluid/node_type.hpp"

namespace lbmlsm::fluid {

const char* to_string(NodeType type) {
  switch (type) {
    case NodeType::FLUID:
      return "fluid";
    case NodeType::SOLID:
      return "solid";
    case NodeType::INACTIVE:
      return "inactive";
  }
  return "unknown";
}

}  // namespace lbmlsm::fluid
