// libFuzzer target: what a participant (solid_solver, fluid_solver, prescribed_solid) decodes
// from the coupler: the header and raw array frames (decode_coupling_message, as
// Channel::receive_message calls it), the step requests (check_step_request) and the Setup's
// interface node set as the fluid checks it (check_interface_nodes).
//
// Input: one selector byte (bit 0: solid or fluid participant; bit 1: expect the step the
// message carries, so the value checks are reached), then the frames (fuzz_frames.hpp).
// Expected outcomes: a request that passed, or lbmlsm::Error. A finding is a sanitizer report,
// any other exception type, or a request that passed although it breaks what the solvers rely on.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "fuzz_frames.hpp"
#include "lbmlsm/common/scene.hpp"
#include "lbmlsm/common/wire_checks.hpp"

using lbmlsm::fuzz::all_finite;
using lbmlsm::fuzz::decode_frames;
using lbmlsm::fuzz::require;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const bool solid = (data[0] & 1) != 0;
  const bool follow_step = (data[0] & 2) != 0;
  lbmlsm::CouplingMessage message;
  if (!decode_frames(data + 1, size - 1, "coupler", message)) return 0;
  const lbmlsm::proto::Envelope& request = message.envelope;
  using lbmlsm::proto::Envelope;
  if (request.has_setup()) {
    const auto& setup = request.setup();
    try {
      lbmlsm::check_interface_nodes(setup.interface(), "the solid");
      const auto& in = setup.interface();
      const int n3 = 3 * in.node_ids_size();
      require(in.reference_positions_size() == n3 && in.initial_positions_size() == n3 &&
              in.initial_velocities_size() == n3);
      for (const auto* a : {&in.reference_positions(), &in.initial_positions(), &in.initial_velocities()})
        for (double v : *a) require(std::isfinite(v));
    } catch (const lbmlsm::Error&) {
    }
    (void)lbmlsm::scene_to_text(setup.scenario());
    return 0;
  }
  const Envelope::BodyCase body = solid ? Envelope::kSolidStep : Envelope::kFluidStep;
  std::int64_t carried = solid ? request.solid_step().step() : request.fluid_step().step();
  // steps_done + 1 == carried; the subtraction must not overflow (a step of INT64_MIN).
  const std::int64_t steps_done =
      follow_step && carried > INT64_MIN ? carried - 1 : static_cast<std::int64_t>(0);
  try {
    if (!lbmlsm::check_step_request(message, body, steps_done)) {
      require(request.has_shutdown());
      return 0;
    }
  } catch (const lbmlsm::Error&) {
    return 0;
  }
  require(request.body_case() == body);
  require((solid ? request.solid_step().step() : request.fluid_step().step()) == steps_done + 1);
  for (const auto& a : message.arrays) require(all_finite(a));
  return 0;
}
