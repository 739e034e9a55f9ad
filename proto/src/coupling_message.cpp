#include "lbmlsm/common/coupling_message.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm {

namespace {

/// A heap buffer handed to ZeroMQ with its deallocator: its address never changes when the
/// zmq::message_t that holds it is moved, unlike ZeroMQ's in-place storage of small messages.
zmq::message_t owned_message(std::size_t values) {
  if (values == 0) return zmq::message_t();
  double* buffer = new double[values];
  return zmq::message_t(buffer, values * sizeof(double),
                        [](void* data, void*) { delete[] static_cast<double*>(data); }, nullptr);
}

/// Pointers to the repeated double array fields of a body, in frame order (null entries for a
/// body without arrays).
std::vector<google::protobuf::RepeatedField<double>*> array_fields(proto::Envelope& e) {
  switch (e.body_case()) {
    case proto::Envelope::kSolidStep:
      return {e.mutable_solid_step()->mutable_fluid_forces()};
    case proto::Envelope::kSolidState:
      return {e.mutable_solid_state()->mutable_positions(), e.mutable_solid_state()->mutable_velocities()};
    case proto::Envelope::kFluidStep:
      return {e.mutable_fluid_step()->mutable_positions(), e.mutable_fluid_step()->mutable_velocities()};
    case proto::Envelope::kFluidForces:
      return {e.mutable_fluid_forces()->mutable_forces()};
    default:
      return {};
  }
}

}  // namespace

ArrayFrame::ArrayFrame(std::size_t values) : message_(owned_message(values)) {}

ArrayFrame::ArrayFrame(const double* values, std::size_t count) : message_(owned_message(count)) {
  if (count > 0) std::memcpy(message_.data(), values, count * sizeof(double));
}

ArrayFrame ArrayFrame::adopt(zmq::message_t&& message) {
  ArrayFrame frame;
  // ZeroMQ keeps messages of up to 33 bytes inside the message object (they move with it) and
  // may hand out frames at any offset of its receive buffer: copy those once, keep the others.
  constexpr std::size_t kInPlaceLimit = 64;
  const bool aligned = reinterpret_cast<std::uintptr_t>(message.data()) % alignof(double) == 0;
  if (message.size() > kInPlaceLimit && aligned) {
    frame.message_ = std::move(message);
  } else {
    frame.message_ = owned_message(message.size() / sizeof(double));
    if (message.size() > 0) std::memcpy(frame.message_.data(), message.data(), frame.message_.size());
  }
  return frame;
}

const std::vector<std::string>& array_field_names(proto::Envelope::BodyCase body) {
  static const std::vector<std::string> none, forces_in{"fluid_forces"},
      state{"positions", "velocities"}, forces_out{"forces"};
  switch (body) {
    case proto::Envelope::kSolidStep: return forces_in;
    case proto::Envelope::kSolidState:
    case proto::Envelope::kFluidStep: return state;
    case proto::Envelope::kFluidForces: return forces_out;
    default: return none;
  }
}

std::vector<std::int64_t> declared_array_values(const proto::Envelope& e) {
  switch (e.body_case()) {
    case proto::Envelope::kSolidStep: return {e.solid_step().fluid_forces_values()};
    case proto::Envelope::kSolidState:
      return {e.solid_state().positions_values(), e.solid_state().velocities_values()};
    case proto::Envelope::kFluidStep:
      return {e.fluid_step().positions_values(), e.fluid_step().velocities_values()};
    case proto::Envelope::kFluidForces: return {e.fluid_forces().forces_values()};
    default: return {};
  }
}

void declare_array_values(proto::Envelope& e, const std::vector<ArrayFrame>& arrays) {
  const auto n = [&](std::size_t k) {
    return k < arrays.size() ? static_cast<std::int64_t>(arrays[k].size()) : std::int64_t{0};
  };
  switch (e.body_case()) {
    case proto::Envelope::kSolidStep: e.mutable_solid_step()->set_fluid_forces_values(n(0)); break;
    case proto::Envelope::kSolidState:
      e.mutable_solid_state()->set_positions_values(n(0));
      e.mutable_solid_state()->set_velocities_values(n(1));
      break;
    case proto::Envelope::kFluidStep:
      e.mutable_fluid_step()->set_positions_values(n(0));
      e.mutable_fluid_step()->set_velocities_values(n(1));
      break;
    case proto::Envelope::kFluidForces: e.mutable_fluid_forces()->set_forces_values(n(0)); break;
    default: break;
  }
}

void arrays_from_fields(CouplingMessage& message) {
  const auto fields = array_fields(message.envelope);
  if (message.arrays.size() == fields.size()) {
    // Already in frames (raw); the fields must then be empty (checked by Channel::receive).
    return;
  }
  LBMLSM_ASSERT(message.arrays.empty());
  for (auto* field : fields) {
    message.arrays.emplace_back(field->data(), static_cast<std::size_t>(field->size()));
    field->Clear();
  }
}

void arrays_to_fields(CouplingMessage& message) {
  const auto fields = array_fields(message.envelope);
  for (std::size_t k = 0; k < fields.size() && k < message.arrays.size(); ++k) {
    const ArrayFrame& a = message.arrays[k];
    fields[k]->Clear();
    fields[k]->Add(a.begin(), a.end());
  }
  message.arrays.clear();
  declare_array_values(message.envelope, {});  // counts describe frames only
}

long first_non_finite_index(const double* values, std::size_t count) {
  // A double is NaN or ±inf iff its exponent bits are all set. Blocks of kBlock values are
  // tested without an early exit (a loop GCC vectorises: AND, compare, OR over the block), and
  // only a block that holds one is searched value by value, so the usual all-finite frame is
  // one streaming pass (the coupler checks ≈ 15 MB per paper-scale step).
  constexpr std::size_t kBlock = 512;
  constexpr std::uint64_t kExponent = 0x7ff0000000000000ULL;
  for (std::size_t start = 0; start < count; start += kBlock) {
    const std::size_t end = std::min(count, start + kBlock);
    std::uint64_t any = 0;
    for (std::size_t i = start; i < end; ++i) {
      std::uint64_t bits;
      std::memcpy(&bits, values + i, sizeof bits);
      any |= static_cast<std::uint64_t>((bits & kExponent) == kExponent);
    }
    if (any == 0) continue;
    for (std::size_t i = start; i < end; ++i)
      if (!std::isfinite(values[i])) return static_cast<long>(i);
  }
  return -1;
}

}  // namespace lbmlsm
