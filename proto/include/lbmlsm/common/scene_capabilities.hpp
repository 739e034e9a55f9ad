#pragma once
/// @file scene_capabilities.hpp
/// Which `Hello.capabilities` a participant must list to run a scene (docs/protocol.md,
/// Capabilities). A scene field that the chosen participant does not implement is refused, not
/// ignored: the coupler checks every participant right after its handshake, and the launcher's
/// `check` compares the capabilities a participant's `--check` plan lists before anything runs.
#include <string>
#include <vector>

#include "lbmlsm/proto/coupling.pb.h"
#include "lbmlsm/proto/scenario.pb.h"

namespace lbmlsm {

/// One use of a capability by a scene: the capability string, the scene field that needs it
/// and what the participant must do with it.
struct CapabilityUse {
  std::string capability;  ///< e.g. "wall"
  std::string field;       ///< e.g. "wall"
  std::string why;         ///< e.g. "apply the wall forces of Eqs. (18)-(19) to the LSM nodes"
};

/// The capabilities that a participant of `role` needs for `scenario`, in schema order.
/// (`checkpoint` is not in it: the coupler asks for it only when it checkpoints or restarts.)
std::vector<CapabilityUse> required_capabilities(const proto::Scenario& scenario, proto::Role role);

/// Throws lbmlsm::Error for the first use whose capability `capabilities` lacks, naming the
/// field, the participant and why: "the scene sets wall, which prescribed_solid does not
/// implement (its Hello does not list the \"wall\" capability): ...".
void check_capabilities(const proto::Scenario& scenario, proto::Role role,
                        const std::string& participant, const std::vector<std::string>& capabilities);

}  // namespace lbmlsm
