#pragma once
/// @file wire_checks.hpp
/// Checks of the messages that arrive from the wire (docs/protocol.md), as pure functions of
/// the received message, so that the participants, the coupler and the tests run exactly the
/// same checks. Each throws lbmlsm::Error with a message naming the sender, the field and the
/// node; none trusts a size or a value the peer sent.
#include <string>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/proto/coupling.pb.h"

namespace lbmlsm {

/// The interface node set the solid announces in Ready (and the fluid receives in Setup):
/// n node ids, 3n finite reference and initial positions, 3n finite initial velocities, a
/// finite node mass >= 0. `process` names the sender in the message.
void check_interface_nodes(const proto::InterfaceNodes& interface, const std::string& process);

}  // namespace lbmlsm
