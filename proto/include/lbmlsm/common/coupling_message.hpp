#pragma once
/// @file coupling_message.hpp
/// One coupling message as it travels (docs/protocol.md, "Raw array frames"): the protobuf
/// header (an Envelope) and, for the four step messages, its per-node arrays as raw frames of
/// little-endian float64. Each array lives in a ZeroMQ message of its own, so the coupler
/// forwards the solid's positions and velocities to the fluid (and the fluid's forces to the
/// solid) by moving the message: no parsing, no re-serialising, no copy in the coupler.
///
/// The arrays of a body, in frame order (frame 1, 2 after the header frame 0):
///   solid_step:   fluid_forces             (0 or 3n values)
///   solid_state:  positions, velocities    (3n each; 0 without a fluid)
///   fluid_step:   positions, velocities    (3n each)
///   fluid_forces: forces                   (3n)
/// Every other body has none. A peer that did not negotiate raw arrays sends and receives the
/// same arrays in the Envelope's `repeated double` fields; Channel converts at the edge, so the
/// code above it always sees `arrays`.
#include <bit>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <zmq.hpp>

#include "lbmlsm/proto/coupling.pb.h"

namespace lbmlsm {

static_assert(std::endian::native == std::endian::little,
              "raw array frames are little-endian float64: this build would need a byte swap");

class SharedSegment;

/// One raw array frame: `size()` float64 values in a ZeroMQ message. The data pointer is
/// 8-byte aligned and stable when the frame is moved (small or misaligned frames received
/// from ZeroMQ are copied once into an owned buffer).
class ArrayFrame {
 public:
  ArrayFrame() = default;
  /// `values` uninitialised values, to be filled through data().
  explicit ArrayFrame(std::size_t values);
  /// A copy of `count` values.
  ArrayFrame(const double* values, std::size_t count);
  /// Takes a received frame. Its byte length must be a multiple of 8 (checked by the caller
  /// against the header's count).
  static ArrayFrame adopt(zmq::message_t&& message);

  std::size_t size() const { return message_.size() / sizeof(double); }
  bool empty() const { return message_.size() == 0; }
  const double* data() const { return static_cast<const double*>(message_.data()); }
  double* data() { return static_cast<double*>(message_.data()); }
  const double* begin() const { return data(); }
  const double* end() const { return data() + size(); }
  std::vector<double> to_vector() const { return {begin(), end()}; }

  /// The ZeroMQ message, for sending (sending empties it).
  zmq::message_t& message() { return message_; }

  /// Shared-memory arrays (shared_segment.hpp): the segment the values lie in (null for a frame
  /// of its own), their byte offset there, and the writer's message number they came with (0:
  /// written here, not sent yet). A received frame stays valid until its writer's second next
  /// message; code that keeps the values longer copies them (ArrayFrame(data(), size())).
  const std::shared_ptr<SharedSegment>& segment() const { return segment_; }
  std::size_t segment_offset() const { return segment_offset_; }
  std::uint64_t sequence() const { return sequence_; }

 private:
  friend ArrayFrame shared_array_frame(const std::shared_ptr<SharedSegment>& segment, std::size_t offset,
                                       std::size_t values, std::uint64_t sequence);
  zmq::message_t message_;
  std::shared_ptr<SharedSegment> segment_;
  std::size_t segment_offset_ = 0;
  std::uint64_t sequence_ = 0;
};

/// A header and its array frames, in the order of the table above.
struct CouplingMessage {
  proto::Envelope envelope;
  std::vector<ArrayFrame> arrays;

  CouplingMessage() = default;
  explicit CouplingMessage(proto::Envelope e) : envelope(std::move(e)) {}
};

/// The array fields of a body, in frame order ("positions", "velocities"); empty for a body
/// without arrays.
const std::vector<std::string>& array_field_names(proto::Envelope::BodyCase body);

/// The per-array value counts the header declares (`*_values`), in frame order.
std::vector<std::int64_t> declared_array_values(const proto::Envelope& envelope);

/// Sets the header's `*_values` counts from `arrays` (raw sending).
void declare_array_values(proto::Envelope& envelope, const std::vector<ArrayFrame>& arrays);

/// Moves the values of the `repeated double` array fields into frames (a peer without raw
/// arrays) and clears those fields. Every array body then has exactly its number of frames.
void arrays_from_fields(CouplingMessage& message);

/// Copies the frames into the `repeated double` fields (sending to a peer without raw arrays,
/// or for code that wants a plain Envelope) and clears the frames.
void arrays_to_fields(CouplingMessage& message);

/// Index of the first NaN/Inf in values[0, count), or −1 when all are finite.
long first_non_finite_index(const double* values, std::size_t count);

}  // namespace lbmlsm
