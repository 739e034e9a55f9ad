// libFuzzer target: what the coupler decodes from a participant: the header and raw array
// frames (decode_coupling_message), Ready's interface node set and initial observables, the
// solid's SolidState arrays (check_solid_arrays) and the fluid's FluidForces (check_fluid_forces)
// with their size, step and NaN checks, and observables (check_finite_message), as
// coupler/app/co_simulation_handshake.cpp and co_simulation_step.cpp call them.
//
// Input: one selector byte (bit 0: a fluid is present; bit 1: observables requested; bit 2:
// expect the step the reply carries), then the frames (fuzz_frames.hpp). The interface is 4
// nodes. Expected outcomes: a reply that passed, or lbmlsm::Error. A finding is a sanitizer
// report, any other exception type, or a reply that passed although the coupler would then
// forward a wrong number of values or a NaN to the other solver.
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "fuzz_frames.hpp"
#include "lbmlsm/common/channel.hpp"  // body_name
#include "lbmlsm/common/wire_checks.hpp"

namespace {

using lbmlsm::fuzz::all_finite;
using lbmlsm::fuzz::decode_frames;
using lbmlsm::fuzz::require;

lbmlsm::proto::InterfaceNodes four_nodes() {
  lbmlsm::proto::InterfaceNodes in;
  for (int k = 0; k < 4; ++k) {
    in.add_node_ids(10 * k + 7);
    for (int c = 0; c < 3; ++c) {
      in.add_reference_positions(k + c);
      in.add_initial_positions(k + c);
      in.add_initial_velocities(0.0);
    }
  }
  in.set_node_mass(1.0);
  return in;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const bool fluid = (data[0] & 1) != 0;
  const bool want_observables = (data[0] & 2) != 0;
  const bool follow_step = (data[0] & 4) != 0;
  lbmlsm::CouplingMessage message;
  if (!decode_frames(data + 1, size - 1, "fuzz_participant", message)) return 0;
  const lbmlsm::proto::Envelope& reply = message.envelope;
  static const lbmlsm::proto::InterfaceNodes interface = four_nodes();
  try {
    if (reply.has_ready()) {
      const auto& ready = reply.ready();
      lbmlsm::check_interface_nodes(ready.interface(), "fuzz_participant");
      lbmlsm::check_finite_message(ready.solid_observables(), "fuzz_participant", 0, "observables");
      lbmlsm::check_finite_message(ready.fluid_observables(), "fuzz_participant", 0, "observables");
      const auto& in = ready.interface();
      const int n3 = 3 * in.node_ids_size();
      require(in.reference_positions_size() == n3 && in.initial_positions_size() == n3 &&
              in.initial_velocities_size() == n3 && std::isfinite(in.node_mass()));
      require(lbmlsm::first_non_finite(ready.solid_observables()).empty());
    } else if (reply.has_solid_state()) {
      const auto& state = reply.solid_state();
      const std::int64_t step = follow_step ? state.step() : 1;
      // The coupler's order: the step, then (with a fluid) the arrays, then observables.
      LBMLSM_CHECK(state.step() == step, "step");
      if (fluid) {
        lbmlsm::check_solid_arrays(message.arrays[0], message.arrays[1], step, interface, "solid_solver");
        require(message.arrays[0].size() == 12 && message.arrays[1].size() == 12);
        require(all_finite(message.arrays[0]) && all_finite(message.arrays[1]));
      }
      if (want_observables) {
        lbmlsm::check_finite_message(state.observables(), "solid_solver", step, "observables");
        require(lbmlsm::first_non_finite(state.observables()).empty());
      }
    } else if (reply.has_fluid_forces()) {
      const auto& forces = reply.fluid_forces();
      const std::int64_t step = follow_step ? forces.step() : 1;
      lbmlsm::check_fluid_forces(forces, message.arrays[0], step, interface, "fluid_solver");
      require(forces.step() == step && message.arrays[0].size() == 12 && all_finite(message.arrays[0]));
      if (want_observables) {
        lbmlsm::check_finite_message(forces.observables(), "fluid_solver", step, "observables");
        require(lbmlsm::first_non_finite(forces.observables()).empty());
      }
    } else {
      // Hello, Goodbye, Error, ...: the coupler only reads strings and integers from them;
      // the names and the message must survive being formatted.
      (void)lbmlsm::body_name(reply.body_case());
      (void)lbmlsm::first_non_finite(reply);
    }
  } catch (const lbmlsm::Error&) {
  }
  return 0;
}
