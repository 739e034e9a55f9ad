#pragma once
/// @file co_simulation_peer.hpp
/// CoSimulation's view of one participant (internal to the co_simulation*.cpp files): its
/// channel, what its Hello and Ready said, the step timings it reported, and the last message it
/// sent (for failure reports). Also the time helpers those files share.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "co_simulation.hpp"
#include "lbmlsm/common/channel.hpp"
#include "lbmlsm/common/stopwatch.hpp"

namespace lbmlsm::coupler {

/// How long the coupler waits for each Goodbye after Shutdown (docs/protocol.md, Shutdown).
inline constexpr double kGoodbyeWaitSeconds = 5.0;

inline std::chrono::milliseconds seconds_to_ms(double seconds) {
  return std::chrono::milliseconds(static_cast<long long>(1000.0 * seconds));
}

struct CoSimulation::Peer {
  std::string process;  // "solid_solver" / "fluid_solver" until Hello names the implementation
  proto::Role role;
  std::unique_ptr<Channel> channel;
  proto::Ready ready;
  proto::StepTiming reported;  // sum of per-step timings the participant reported
  proto::Goodbye goodbye;
  bool said_goodbye = false;
  bool alive = true;
  std::string implementation;
  std::vector<std::string> capabilities;
  double coupler_wait_seconds = 0;  // coupler blocked on this peer's replies
  std::string last_message = "none";  // for failure reports: what it last sent, and when
  Stopwatch since_last_message;

  /// Adds one step reply's timing to `reported` (compute_parts summed per name).
  void add_timing(const proto::StepTiming& t) {
    reported.set_compute_seconds(reported.compute_seconds() + t.compute_seconds());
    reported.set_exchange_seconds(reported.exchange_seconds() + t.exchange_seconds());
    reported.set_wait_seconds(reported.wait_seconds() + t.wait_seconds());
    for (const auto& [name, seconds] : t.compute_parts()) (*reported.mutable_compute_parts())[name] += seconds;
  }

  bool has_capability(const std::string& name) const {
    return std::find(capabilities.begin(), capabilities.end(), name) != capabilities.end();
  }

  /// Sends a request; a vanished peer is reported with the last message it sent.
  void send(CouplingMessage message) {
    try {
      channel->send(std::move(message));
    } catch (const PeerGone& e) {
      throw PeerGone(e.what() + last_message_context());
    }
  }

  std::string last_message_context() const {
    char ago[64];
    std::snprintf(ago, sizeof ago, "%.1f s before", since_last_message.seconds());
    return "; the last message from " + process + " was " + last_message + ", " + ago;
  }

  /// Receives the reply `body` within `timeout`. A vanished or silent peer is reported with
  /// the last message it sent, so the user sees how far it got.
  CouplingMessage receive(proto::Envelope::BodyCase body, std::chrono::milliseconds timeout) {
    CouplingMessage received;
    const proto::Envelope& message = received.envelope;
    try {
      received = channel->expect(body, timeout);
    } catch (const PeerGone& e) {
      throw PeerGone(e.what() + last_message_context());
    } catch (const PeerTimeout& e) {
      throw PeerTimeout(e.what() + last_message_context());
    }
    last_message = body_name(message.body_case());
    std::int64_t step = 0;
    if (message.has_solid_state()) step = message.solid_state().step();
    if (message.has_fluid_forces()) step = message.fluid_forces().step();
    if (step > 0) last_message += " of step " + std::to_string(step);
    since_last_message.restart();
    return received;
  }

  /// Sends a step request and receives its reply `body` within `timeout`; adds the time blocked
  /// on the reply to coupler_wait_seconds and raises `slowest_reply_seconds` to this reply's
  /// wait if it is longer.
  CouplingMessage request(CouplingMessage message, proto::Envelope::BodyCase body, std::chrono::milliseconds timeout,
                          double& slowest_reply_seconds) {
    send(std::move(message));
    Stopwatch waited;
    const double blocked_before = channel->statistics().wait_seconds;
    CouplingMessage reply = receive(body, timeout);
    // Blocked time only: the parsing of the reply is the channel's exchange time.
    coupler_wait_seconds += channel->statistics().wait_seconds - blocked_before;
    slowest_reply_seconds = std::max(slowest_reply_seconds, waited.seconds());
    return reply;
  }
};

}  // namespace lbmlsm::coupler
