#pragma once
/// @file fuzz_frames.hpp
/// The input layout of the message fuzz targets: one selector byte, then up to 5 frames, each
/// a little-endian uint32 byte count and that many bytes (the last frame takes what is left
/// when the count runs past the end). Frame 0 is the header (an Envelope), the others are the
/// raw array frames that follow it (docs/protocol.md, "Raw array frames"); they go through
/// decode_coupling_message as Channel::receive_message hands them over. Also the oracle
/// helpers both message targets share.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include <zmq.hpp>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/common/coupling_message.hpp"
#include "lbmlsm/common/wire_checks.hpp"

namespace lbmlsm::fuzz {

inline std::vector<zmq::message_t> split_frames(const std::uint8_t* data, std::size_t size) {
  std::vector<zmq::message_t> frames;
  std::size_t at = 0;
  while (frames.size() < 5 && (at < size || frames.empty())) {
    std::uint32_t count = 0;
    if (size - at >= 4) {
      std::memcpy(&count, data + at, 4);
      at += 4;
    } else {
      count = static_cast<std::uint32_t>(size - at);
    }
    const std::size_t take = std::min<std::size_t>(count, size - at);
    frames.emplace_back(data + at, take);
    at += take;
  }
  return frames;
}

/// A finding: a check let through what the code after it relies on. Aborts, so that libFuzzer
/// reports the input as a crash and writes it to a crash-* file.
inline void require(bool ok) {
  if (!ok) std::abort();
}

inline bool all_finite(const ArrayFrame& values) {
  for (double v : values)
    if (!std::isfinite(v)) return false;
  return true;
}

/// Splits the frames after the selector byte (`data`, `size`: the input without it) and decodes
/// them as Channel::receive_message does (no shared arrays negotiated), the sender named
/// `peer`. Returns false when decoding refused the message with lbmlsm::Error (an expected
/// outcome). A decoded message must carry exactly one array per array field of its body (what
/// the solvers and the coupler index): otherwise a finding.
inline bool decode_frames(const std::uint8_t* data, std::size_t size, const std::string& peer,
                          CouplingMessage& message) {
  std::vector<zmq::message_t> frames = split_frames(data, size);
  zmq::message_t header = std::move(frames.front());
  frames.erase(frames.begin());
  try {
    std::int64_t received = 0;
    message = decode_coupling_message(header, std::move(frames), peer, received);
  } catch (const Error&) {
    return false;
  }
  require(message.arrays.size() == array_field_names(message.envelope.body_case()).size());
  return true;
}

}  // namespace lbmlsm::fuzz
