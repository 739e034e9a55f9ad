#pragma once
/// @file fuzz_frames.hpp
/// The input layout of the message fuzz targets: one selector byte, then up to 5 frames, each
/// a little-endian uint32 byte count and that many bytes (the last frame takes what is left
/// when the count runs past the end). Frame 0 is the header (an Envelope), the others are the
/// raw array frames that follow it (docs/protocol.md, "Raw array frames"); they go through
/// decode_coupling_message as Channel::receive_message hands them over.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include <zmq.hpp>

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

}  // namespace lbmlsm::fuzz
