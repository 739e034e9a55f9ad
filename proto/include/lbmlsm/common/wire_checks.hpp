#pragma once
/// @file wire_checks.hpp
/// Decoding and checks of the messages that arrive from the wire (docs/protocol.md), as pure
/// functions of the received frames or message, so that the participants, the coupler, the
/// tests and the fuzz targets (fuzz/) run exactly the same checks. Each throws lbmlsm::Error with a message naming the sender, the field and the
/// node; none trusts a size or a value the peer sent.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include <zmq.hpp>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/common/coupling_message.hpp"
#include "lbmlsm/common/shared_segment.hpp"
#include "lbmlsm/proto/coupling.pb.h"

namespace lbmlsm {

/// One ZeroMQ frame as a proto::Envelope. Throws lbmlsm::Error naming `peer_name` and the size
/// when the bytes are not an Envelope (or exceed protobuf's 2 GiB message limit).
proto::Envelope decode_envelope(const void* data, std::size_t size, const std::string& peer_name);

/// A received message: the header frame and the frames after it (docs/protocol.md, "Raw array
/// frames"). With frames, exactly one per array of the body, each of 8 x the header's declared
/// count bytes, and the repeated fields empty; without, the declared counts 0 and the repeated
/// fields moved into `arrays`. Adds the bytes received to `received`. Throws lbmlsm::Error
/// naming `peer_name`, the field and the sizes. With shared arrays (`shared`: the channel's
/// reader, null when they were not negotiated) the header's `shared_arrays` name the arrays
/// instead: one per array, no frames, each resolved and checked by SharedArrayReader::resolve.
CouplingMessage decode_coupling_message(const zmq::message_t& header, std::vector<zmq::message_t>&& extra,
                                        const std::string& peer_name, std::int64_t& received,
                                        SharedArrayReader* shared = nullptr);

/// Participant side: checks the request of step `steps_done + 1` of kind `body` (solid_step or
/// fluid_step). Returns false for Shutdown. Another message kind, another step or a NaN/Inf in
/// the request's arrays throws lbmlsm::Error; the NaN/Inf pass is skipped for a request whose
/// `arrays_checked` says the coupler has already checked these very values (lbmlsm's coupler
/// does for every array it forwards from a checked reply: reading 15 MB a second time per
/// paper-scale step cost the participants ≈ 0.4 ms of it, docs/performance.md). (Array sizes are
/// each solver's check: only it knows its interface.)
bool check_step_request(const CouplingMessage& request, proto::Envelope::BodyCase body,
                        std::int64_t steps_done);

/// Where a participant stands in the sequence of step requests: the last step it computed, the
/// sub-iteration of it (implicit coupling, docs/protocol.md "Sub-iterations"), and whether it
/// can repeat a step at all (it lists the "implicit_coupling" capability).
struct StepPosition {
  std::int64_t steps_done = 0;
  int iteration = 0;
  bool repeatable = false;
};

/// As above, with sub-iterations: a request with iteration 0 must be for step steps_done + 1,
/// one with iteration k > 0 for step steps_done again and k = iteration + 1, and only to a
/// repeatable participant. Throws lbmlsm::Error naming both steps and iterations.
bool check_step_request(const CouplingMessage& request, proto::Envelope::BodyCase body,
                        const StepPosition& position);

/// The iteration field of a SolidStep or FluidStep request.
int request_iteration(const proto::Envelope& request);

/// The interface node set the solid announces in Ready (and the fluid receives in Setup):
/// n node ids, 3n finite reference and initial positions, 3n finite initial velocities, a
/// finite node mass >= 0. `process` names the sender in the message.
void check_interface_nodes(const proto::InterfaceNodes& interface, const std::string& process);

/// The first non-finite floating-point field of `message` (recursively), as "path = value", or
/// "" when all are finite. Observables are checked with it, so a field added to the protocol
/// is checked without anyone remembering to.
std::string first_non_finite(const google::protobuf::Message& message, const std::string& prefix = "");

/// Stops the run at `step` if an observables message holds a NaN or an infinity.
void check_finite_message(const google::protobuf::Message& message, const std::string& process,
                          std::int64_t step, const std::string& what);

/// Coupler side: the solid's positions and velocities of step `step` (forwarded to the fluid)
/// must be 3n finite values each for the `interface` the solid announced.
void check_solid_arrays(const ArrayFrame& positions, const ArrayFrame& velocities, std::int64_t step,
                        const proto::InterfaceNodes& interface, const std::string& process);

/// Coupler side: the fluid's reply to step `step`: the step it answers and 3n finite forces.
/// (Its observables: check_finite_message.)
void check_fluid_forces(const proto::FluidForces& header, const ArrayFrame& forces, std::int64_t step,
                        const proto::InterfaceNodes& interface, const std::string& process);

}  // namespace lbmlsm
