#include "lbmlsm/common/wire_checks.hpp"

#include <climits>
#include <cmath>
#include <cstdint>
#include <sstream>

#include "lbmlsm/common/channel.hpp"
#include "lbmlsm/common/participant.hpp"

namespace lbmlsm {

proto::Envelope decode_envelope(const void* data, std::size_t size, const std::string& peer_name) {
  // ParseFromArray takes an int: a larger frame would wrap to a negative size.
  LBMLSM_CHECK(size <= static_cast<std::size_t>(INT_MAX),
               "malformed message from " << peer_name << " (" << size
                                         << " bytes): larger than protobuf's 2 GiB message limit");
  proto::Envelope message;
  LBMLSM_CHECK(message.ParseFromArray(data, static_cast<int>(size)),
               "malformed message from " << peer_name << " (" << size
                                         << " bytes): not a lbmlsm.proto.Envelope");
  return message;
}

CouplingMessage decode_coupling_message(const zmq::message_t& header, std::vector<zmq::message_t>&& extra,
                                        const std::string& peer_name, std::int64_t& received,
                                        SharedArrayReader* shared) {
  CouplingMessage message(decode_envelope(header.data(), header.size(), peer_name));
  received = static_cast<std::int64_t>(header.size());
  const auto body = message.envelope.body_case();
  const auto& names = array_field_names(body);
  const std::vector<std::int64_t> declared = declared_array_values(message.envelope);
  if (message.envelope.shared_arrays_size() > 0) {
    // Shared-memory arrays (docs/protocol.md): one descriptor per array, no frames.
    LBMLSM_CHECK(shared != nullptr, "malformed message from " << peer_name << ": " << body_name(body)
                                                              << " names shared arrays, which were not "
                                                                 "negotiated (Welcome.shared_arrays)");
    LBMLSM_CHECK(extra.empty(), "malformed message from " << peer_name << ": " << body_name(body)
                                                          << " carries both shared arrays and " << extra.size()
                                                          << " array frames");
    LBMLSM_CHECK(static_cast<std::size_t>(message.envelope.shared_arrays_size()) == names.size(),
                 "malformed message from " << peer_name << ": " << body_name(body) << " has " << names.size()
                                           << " arrays, the header names "
                                           << message.envelope.shared_arrays_size() << " shared arrays");
    for (std::size_t k = 0; k < names.size(); ++k) {
      const std::string context = "malformed message from " + peer_name + ": shared array " + body_name(body) +
                                  "." + names[k];
      message.arrays.push_back(shared->resolve(message.envelope.shared_arrays(static_cast<int>(k)), declared[k],
                                               context));
      received += static_cast<std::int64_t>(message.arrays.back().size() * sizeof(double));
    }
    message.envelope.clear_shared_arrays();
    CouplingMessage fields_only(message.envelope);
    arrays_from_fields(fields_only);
    for (std::size_t k = 0; k < names.size(); ++k)
      LBMLSM_CHECK(fields_only.arrays[k].empty(),
                   "malformed message from " << peer_name << ": " << body_name(body) << "." << names[k]
                                             << " is both a shared array and a repeated field");
  } else if (!extra.empty()) {
    // Raw arrays (docs/protocol.md, "Raw array frames"): exactly one frame per array of the
    // body, each of 8 × the declared count bytes; the repeated fields stay empty.
    LBMLSM_CHECK(extra.size() == names.size(),
                 "malformed message from " << peer_name << ": " << body_name(body) << " has "
                                           << names.size() << " array frames, the message carries "
                                           << extra.size() << " frames after the header");
    for (std::size_t k = 0; k < names.size(); ++k) {
      const std::size_t bytes = extra[k].size();
      LBMLSM_CHECK(declared[k] >= 0 && bytes == static_cast<std::size_t>(declared[k]) * sizeof(double),
                   "malformed message from " << peer_name << ": " << body_name(body) << "." << names[k]
                                             << "_values = " << declared[k] << " declares "
                                             << declared[k] * 8 << " bytes, array frame " << k + 1
                                             << " has " << bytes << " bytes");
      received += static_cast<std::int64_t>(bytes);
      message.arrays.push_back(ArrayFrame::adopt(std::move(extra[k])));
    }
    CouplingMessage fields_only(message.envelope);
    arrays_from_fields(fields_only);
    for (std::size_t k = 0; k < names.size(); ++k)
      LBMLSM_CHECK(fields_only.arrays[k].empty(),
                   "malformed message from " << peer_name << ": " << body_name(body) << "." << names[k]
                                             << " is both a raw frame and a repeated field");
  } else {
    for (std::size_t k = 0; k < names.size(); ++k)
      LBMLSM_CHECK(declared[k] == 0,
                   "malformed message from " << peer_name << ": " << body_name(body) << "." << names[k]
                                             << "_values = " << declared[k]
                                             << ", but no array frames follow the header");
    arrays_from_fields(message);  // a peer without raw arrays: the repeated fields into frames
  }
  return message;
}

bool check_step_request(const CouplingMessage& message, proto::Envelope::BodyCase body,
                        std::int64_t steps_done) {
  return check_step_request(message, body, StepPosition{steps_done, 0, false});
}

int request_iteration(const proto::Envelope& request) {
  if (request.has_solid_step()) return request.solid_step().iteration();
  if (request.has_fluid_step()) return request.fluid_step().iteration();
  return 0;
}

bool check_step_request(const CouplingMessage& message, proto::Envelope::BodyCase body,
                        const StepPosition& position) {
  const std::int64_t steps_done = position.steps_done;
  const proto::Envelope& request = message.envelope;
  if (request.body_case() == proto::Envelope::kShutdown) return false;
  LBMLSM_CHECK(request.body_case() == body, "protocol error: expected " << body_name(body)
                                                                         << " or shutdown, got "
                                                                         << body_name(request.body_case()));
  const std::int64_t step = body == proto::Envelope::kSolidStep ? request.solid_step().step()
                                                                : request.fluid_step().step();
  const int iteration = request_iteration(request);
  if (iteration != 0) {
    // A repeat of the step just computed (implicit coupling): only for a participant that can
    // restore its state at the step start, and only in order.
    LBMLSM_CHECK(position.repeatable, "protocol error: coupler sent iteration " << iteration << " of step " << step
                                          << ", but this participant cannot repeat a step (its Hello does not "
                                             "list the \"implicit_coupling\" capability)");
    LBMLSM_CHECK(step == steps_done && iteration == position.iteration + 1,
                 "protocol error: expected step " << steps_done + 1 << " or iteration " << position.iteration + 1
                                                  << " of step " << steps_done << ", coupler sent iteration "
                                                  << iteration << " of step " << step);
  } else {
    LBMLSM_CHECK(step == steps_done + 1, "protocol error: expected step " << steps_done + 1
                                                                           << ", coupler sent step " << step);
  }
  // A NaN/Inf input would silently turn the solver's state into garbage: refuse it here, once
  // for every participant, naming the value, unless the coupler says it has checked exactly
  // these values already (arrays_checked: it stops the run itself, naming the node, on a NaN in
  // any reply it forwards), so that no array is read twice on the step's critical path.
  const auto& names = array_field_names(body);
  LBMLSM_CHECK(message.arrays.size() == names.size(),
               "protocol error: " << body_name(body) << " with " << message.arrays.size()
                                  << " arrays, expected " << names.size());
  const bool checked = body == proto::Envelope::kSolidStep ? request.solid_step().arrays_checked()
                                                           : request.fluid_step().arrays_checked();
  if (checked) return true;
  for (std::size_t k = 0; k < names.size(); ++k)
    check_finite_input((body_name(body) + "." + names[k]).c_str(), message.arrays[k], step);
  return true;
}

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

/// Stops the run at `step` if an exchanged array holds a NaN or an infinity, naming the
/// interface node (the solid's id) and the component. One read-only pass over the frame.
void check_finite_array(const ArrayFrame& values, const char* field, const std::string& process,
                        std::int64_t step, const google::protobuf::RepeatedField<std::int64_t>& node_ids) {
  const long k = first_non_finite_index(values.data(), values.size());
  if (k < 0) return;
  const int node = static_cast<int>(k / 3);
  std::ostringstream s;
  s << process << " sent a non-finite " << field << " value (" << values.data()[k] << ") at step " << step
    << " for interface node " << (node < node_ids.size() ? node_ids[node] : node) << " (index "
    << node << "), component " << "xyz"[k % 3]
    << "; the run is numerically unstable, stopped at this step";
  throw Error(s.str());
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

std::string first_non_finite(const google::protobuf::Message& message, const std::string& prefix) {
  using google::protobuf::FieldDescriptor;
  const auto* reflection = message.GetReflection();
  std::vector<const FieldDescriptor*> fields;
  reflection->ListFields(message, &fields);
  for (const FieldDescriptor* field : fields) {
    const std::string name = prefix + field->name();
    if (field->cpp_type() == FieldDescriptor::CPPTYPE_DOUBLE) {
      if (field->is_repeated()) {
        for (int i = 0; i < reflection->FieldSize(message, field); ++i) {
          const double v = reflection->GetRepeatedDouble(message, field, i);
          if (!std::isfinite(v)) return name + "[" + std::to_string(i) + "] = " + std::to_string(v);
        }
      } else if (const double v = reflection->GetDouble(message, field); !std::isfinite(v)) {
        return name + " = " + std::to_string(v);
      }
    } else if (field->cpp_type() == FieldDescriptor::CPPTYPE_MESSAGE && !field->is_repeated()) {
      const std::string inner = first_non_finite(reflection->GetMessage(message, field), name + ".");
      if (!inner.empty()) return inner;
    }
  }
  return "";
}

void check_finite_message(const google::protobuf::Message& message, const std::string& process,
                          std::int64_t step, const std::string& what) {
  const std::string bad = first_non_finite(message);
  LBMLSM_CHECK(bad.empty(), process << " reported a non-finite value in its " << what << " at step "
                                    << step << ": " << bad
                                    << "; the run is numerically unstable, stopped at this step");
}

void check_solid_arrays(const ArrayFrame& positions, const ArrayFrame& velocities, std::int64_t step,
                        const proto::InterfaceNodes& interface, const std::string& process) {
  const std::size_t n3 = 3 * static_cast<std::size_t>(interface.node_ids_size());
  LBMLSM_CHECK(positions.size() == n3 && velocities.size() == n3,
               "protocol error: solid sent " << positions.size() << " positions and "
                                             << velocities.size() << " velocities for "
                                             << n3 / 3 << " interface nodes at step " << step);
  check_finite_array(positions, "position", process, step, interface.node_ids());
  check_finite_array(velocities, "velocity", process, step, interface.node_ids());
}

void check_fluid_forces(const proto::FluidForces& header, const ArrayFrame& forces, std::int64_t step,
                        const proto::InterfaceNodes& interface, const std::string& process) {
  LBMLSM_CHECK(header.step() == step, "protocol error: fluid answered step " << header.step()
                                                                            << " to a request for step " << step);
  const std::size_t n3 = 3 * static_cast<std::size_t>(interface.node_ids_size());
  LBMLSM_CHECK(forces.size() == n3, "protocol error: fluid sent " << forces.size()
                                                                  << " force values, expected " << n3);
  check_finite_array(forces, "force", process, step, interface.node_ids());
}

}  // namespace lbmlsm
