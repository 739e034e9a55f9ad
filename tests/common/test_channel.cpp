// The transport: a coupler end and a participant end in one process (separate ZeroMQ contexts,
// as in separate processes), round trip of an envelope, timeouts, and the disconnect detection
// that lets a run end promptly when a peer dies.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <vector>

#include "lbmlsm/common/channel.hpp"
#include "lbmlsm/common/stopwatch.hpp"

using namespace lbmlsm;
using namespace std::chrono_literals;

namespace {
std::string endpoint(const char* tag) {
  return "ipc:///tmp/lbmlsm-test-" + std::to_string(::getpid()) + "-" + tag + ".sock";
}

proto::Envelope hello() {
  proto::Envelope e;
  e.mutable_hello()->set_role(proto::ROLE_SOLID);
  e.mutable_hello()->set_protocol_version(proto::PROTOCOL_VERSION_CURRENT);
  return e;
}
}  // namespace

TEST(Channel, RoundTripPreservesPackedArraysExactly) {
  Channel coupler(Channel::Side::kCoupler, endpoint("rt"), "solid_solver");
  Channel participant(Channel::Side::kParticipant, endpoint("rt"), "coupler");
  participant.send(hello());
  EXPECT_EQ(coupler.receive(5s).body_case(), proto::Envelope::kHello);

  proto::Envelope step;
  step.mutable_fluid_step()->set_step(3);
  for (int i = 0; i < 3000; ++i) step.mutable_fluid_step()->add_positions(1.0 / (i + 1));
  coupler.send(step);
  const proto::Envelope received = participant.receive(5s);
  ASSERT_EQ(received.body_case(), proto::Envelope::kFluidStep);
  ASSERT_EQ(received.fluid_step().positions_size(), 3000);
  for (int i = 0; i < 3000; ++i) EXPECT_EQ(received.fluid_step().positions(i), 1.0 / (i + 1));
  EXPECT_EQ(coupler.statistics().messages_sent, 1);
  EXPECT_GT(coupler.statistics().bytes_sent, 3000 * 8);
}

TEST(Channel, TimeoutIsReportedWithinTolerance) {
  Channel coupler(Channel::Side::kCoupler, endpoint("to"), "solid_solver");
  Stopwatch clock;
  EXPECT_THROW(coupler.receive(300ms), PeerTimeout);
  EXPECT_GE(clock.seconds(), 0.29);
  EXPECT_LT(clock.seconds(), 2.0);
}

TEST(Channel, DeadPeerIsNoticedPromptly) {
  Channel coupler(Channel::Side::kCoupler, endpoint("dp"), "solid_solver");
  {
    Channel participant(Channel::Side::kParticipant, endpoint("dp"), "coupler");
    participant.send(hello());
    EXPECT_EQ(coupler.receive(5s).body_case(), proto::Envelope::kHello);
  }  // the participant's socket closes, as when its process dies
  Stopwatch clock;
  EXPECT_THROW(coupler.receive(0ms), PeerGone);  // waits "forever" but notices the disconnect
  EXPECT_LT(clock.seconds(), 3.0);
}

TEST(Channel, ParticipantNoticesCouplerGoing) {
  auto coupler = std::make_unique<Channel>(Channel::Side::kCoupler, endpoint("cg"), "solid_solver");
  Channel participant(Channel::Side::kParticipant, endpoint("cg"), "coupler");
  participant.send(hello());
  EXPECT_EQ(coupler->receive(5s).body_case(), proto::Envelope::kHello);
  coupler.reset();
  Stopwatch clock;
  EXPECT_THROW(participant.receive(0ms), PeerGone);
  EXPECT_LT(clock.seconds(), 3.0);
}

TEST(Channel, ErrorBodyBecomesUserFacingError) {
  Channel coupler(Channel::Side::kCoupler, endpoint("er"), "solid_solver");
  Channel participant(Channel::Side::kParticipant, endpoint("er"), "coupler");
  proto::Envelope error;
  error.mutable_error()->set_message("shell.substeps = 1: unstable");
  error.mutable_error()->set_step(4);
  participant.send(error);
  try {
    coupler.expect(proto::Envelope::kReady, 5s);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("solid_solver reported an error at step 4: shell.substeps"),
              std::string::npos)
        << e.what();
  }
}

TEST(Channel, UnexpectedMessageIsAProtocolError) {
  Channel coupler(Channel::Side::kCoupler, endpoint("pe"), "solid_solver");
  Channel participant(Channel::Side::kParticipant, endpoint("pe"), "coupler");
  participant.send(hello());
  try {
    coupler.expect(proto::Envelope::kReady, 5s);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("expected ready"), std::string::npos) << e.what();
  }
}

// Raw array frames (docs/protocol.md, "Raw array frames"): the same bits arrive whichever form
// each end sends, and a raw frame is counted at its byte size (8 per value, the header aside).
TEST(Channel, RawFramesAndRepeatedFieldsCarryTheSameBits) {
  Channel coupler(Channel::Side::kCoupler, endpoint("raw"), "solid_solver");
  Channel participant(Channel::Side::kParticipant, endpoint("raw"), "coupler");
  participant.send(hello());
  ASSERT_EQ(coupler.receive(5s).body_case(), proto::Envelope::kHello);
  // Values a decimal or float32 round trip would change; 3000 of them (> ZeroMQ's in-place size).
  std::vector<double> values(3000);
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = (i % 2 ? -1.0 : 1.0) / static_cast<double>(i + 3);
  values[0] = -0.0;
  values[1] = 5e-324;
  for (const bool coupler_raw : {true, false}) {
    for (const bool participant_raw : {true, false}) {
      coupler.set_raw_arrays(coupler_raw);
      participant.set_raw_arrays(participant_raw);
      CouplingMessage step;
      step.envelope.mutable_fluid_step()->set_step(3);
      step.arrays.emplace_back(values.data(), values.size());
      step.arrays.emplace_back(values.data() + 1, values.size() - 1);
      const std::int64_t sent_before = coupler.statistics().bytes_sent;
      coupler.send(std::move(step));
      if (coupler_raw) {
        // The header is a few bytes; the frames are exactly 8 bytes per value.
        EXPECT_LT(coupler.statistics().bytes_sent - sent_before - 8 * (2 * 3000 - 1), 64);
      }
      const CouplingMessage received = participant.receive_message(5s);
      ASSERT_EQ(received.arrays.size(), 2u);
      EXPECT_EQ(received.envelope.fluid_step().positions_size(), 0) << "arrays are moved into frames";
      ASSERT_EQ(received.arrays[0].size(), values.size());
      ASSERT_EQ(received.arrays[1].size(), values.size() - 1);
      EXPECT_EQ(std::memcmp(received.arrays[0].data(), values.data(), 8 * values.size()), 0);
      EXPECT_EQ(std::memcmp(received.arrays[1].data(), values.data() + 1, 8 * (values.size() - 1)), 0);
      // And back: the reply's frame reaches the coupler with the same bits.
      CouplingMessage reply;
      reply.envelope.mutable_fluid_forces()->set_step(3);
      reply.arrays.push_back(ArrayFrame(received.arrays[1].data(), received.arrays[1].size()));
      participant.send(std::move(reply));
      const CouplingMessage back = coupler.expect(proto::Envelope::kFluidForces, 5s);
      ASSERT_EQ(back.arrays.size(), 1u);
      ASSERT_EQ(back.arrays[0].size(), values.size() - 1);
      EXPECT_EQ(std::memcmp(back.arrays[0].data(), values.data() + 1, 8 * (values.size() - 1)), 0)
          << "coupler raw " << coupler_raw << ", participant raw " << participant_raw;
    }
  }
}
