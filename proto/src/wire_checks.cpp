#include "lbmlsm/common/wire_checks.hpp"

#include <climits>
#include <cmath>
#include <cstdint>

#include "lbmlsm/common/coupling_message.hpp"

namespace lbmlsm {

namespace {

/// Throws unless `values` holds 3n finite values, naming `process`, `field` and the node.
void check_node_array(const google::protobuf::RepeatedField<double>& values, int n,
                      const std::string& process, const char* field) {
  LBMLSM_CHECK(values.size() == 3 * n, "protocol error: " << process << " sent " << values.size()
                                                          << " interface " << field << " values for "
                                                          << n << " interface nodes (expected "
                                                          << 3 * static_cast<std::int64_t>(n) << ")");
  const long k = first_non_finite_index(values.data(), static_cast<std::size_t>(values.size()));
  LBMLSM_CHECK(k < 0, "protocol error: " << process << " sent a non-finite interface " << field
                                         << " value (" << values[static_cast<int>(k)]
                                         << ") for interface node " << k / 3 << ", component "
                                         << "xyz"[k % 3]);
}

}  // namespace

void check_interface_nodes(const proto::InterfaceNodes& interface, const std::string& process) {
  // 3n must fit protobuf's int sizes; a larger n is garbage anyway.
  const int n = interface.node_ids_size();
  LBMLSM_CHECK(n <= INT_MAX / 3, "protocol error: " << process << " sent " << n << " interface nodes");
  check_node_array(interface.reference_positions(), n, process, "reference position");
  check_node_array(interface.initial_positions(), n, process, "initial position");
  check_node_array(interface.initial_velocities(), n, process, "initial velocity");
  LBMLSM_CHECK(std::isfinite(interface.node_mass()) && interface.node_mass() >= 0,
               "protocol error: " << process << " sent interface node mass " << interface.node_mass()
                                  << " (must be finite and >= 0)");
}

}  // namespace lbmlsm
