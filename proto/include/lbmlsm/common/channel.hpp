#pragma once
/// @file channel.hpp
/// One end of a coupler <-> participant connection over ZeroMQ (docs/protocol.md).
///
/// The coupler end binds a ROUTER socket on its endpoint and talks to exactly one participant;
/// the participant end connects a DEALER socket. Each ZeroMQ message is one serialized
/// proto::Envelope. ZMTP heartbeats (1 s interval, `heartbeat_timeout` to declare a peer dead)
/// run in ZeroMQ's I/O thread, so a peer that is busy computing still answers them, while a
/// peer that was killed or stopped is noticed within seconds: a socket monitor reports the
/// disconnection and receive() throws PeerGone.
///
/// With CurveSecurity (tcp runs, docs/protocol.md, Security) the connection is authenticated
/// and encrypted with ZeroMQ CURVE: the coupler end is the CURVE server and admits, through
/// its CurveAuthenticator, only the one participant key it was given; a refused connection
/// never delivers a message and does not count as the peer (nor as its disconnection).
#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <zmq.hpp>

#include "lbmlsm/common/curve_auth.hpp"  // before check.hpp: keeps merges apart
#include "lbmlsm/common/check.hpp"
#include "lbmlsm/common/coupling_message.hpp"
#include "lbmlsm/common/shared_segment.hpp"
#include "lbmlsm/proto/coupling.pb.h"

namespace lbmlsm {

/// How long a set-up may take, in multiples of the connect timeout (`--connect-timeout`). The
/// coupler waits this long for each participant's Ready; a participant waits this long plus one
/// connect timeout for its Setup, because the fluid's Setup is sent only after the solid's
/// set-up (at paper scale on a loaded machine the solid's network and Lanczos estimate took
/// 85-106 s, beyond the 60 s default). A peer that dies meanwhile is noticed at once through the
/// ZMTP heartbeats (PeerGone), so the long budget never hangs a run on a dead process.
constexpr double kSetupTimeoutFactor = 10.0;

/// The peer process disconnected (crashed, was killed, or stopped answering heartbeats).
class PeerGone : public Error {
 public:
  using Error::Error;
};

/// No message arrived within the allowed time.
class PeerTimeout : public Error {
 public:
  using Error::Error;
};

/// Traffic and waiting totals of one channel, in seconds and bytes.
struct ChannelStatistics {
  double wait_seconds = 0;      // blocked in receive()
  double exchange_seconds = 0;  // serialising, sending, parsing, converting arrays
  std::int64_t bytes_sent = 0;
  std::int64_t bytes_received = 0;
  std::int64_t messages_sent = 0;
  std::int64_t messages_received = 0;
};

class Channel {
 public:
  enum class Side { kCoupler, kParticipant };

  /// Binds (coupler) or connects (participant) to `endpoint` (ipc://... or tcp://...).
  /// `peer_name` names the other side in error messages ("solid_solver", "coupler").
  /// `curve` enables CURVE (all empty: plain ZMTP, as over ipc).
  Channel(Side side, const std::string& endpoint, std::string peer_name,
          std::chrono::milliseconds heartbeat_timeout = std::chrono::milliseconds(5000),
          const CurveSecurity& curve = {});
  ~Channel();
  Channel(const Channel&) = delete;
  Channel& operator=(const Channel&) = delete;

  /// Coupler side with CURVE: the connections refused so far (address and reason each).
  std::vector<std::string> refused_connections() const;

  /// Renames the peer in error messages (the coupler learns the implementation from Hello).
  void set_peer_name(std::string name) { peer_name_ = std::move(name); }

  /// true: arrays are sent as raw frames after the header (negotiated in Hello/Welcome);
  /// false (the default): in the Envelope's repeated double fields. Receiving accepts both.
  void set_raw_arrays(bool raw) { raw_arrays_ = raw; }
  bool raw_arrays() const { return raw_arrays_; }

  /// true: the per-step arrays pass through shared memory segments in the ipc endpoint's
  /// directory (negotiated in Hello/Welcome, docs/protocol.md, "Shared-memory arrays"; implies
  /// raw arrays). Receiving accepts raw frames and repeated fields as well.
  void set_shared_arrays(bool shared);
  bool shared_arrays() const { return writer_ != nullptr; }

  /// A frame of `values` doubles for the next message sent: in this channel's shared segment
  /// when shared arrays are on (filled in place, sent without a copy), a frame of its own
  /// otherwise.
  ArrayFrame new_array(std::size_t values);

  /// Set-up, with shared arrays on: SharedArrayWriter::reserve (the segment of the step replies,
  /// `arrays` frames of `values` doubles, made and touched before the first step). Otherwise
  /// nothing.
  void reserve_arrays(std::size_t values, std::size_t arrays);

  /// Sends one message; its array frames are moved into ZeroMQ (no copy) when raw arrays are
  /// on, copied into the repeated fields otherwise. A message whose `arrays` is empty sends the
  /// repeated fields' values (converted to frames when raw). On the coupler side a peer must
  /// have sent a message first.
  void send(CouplingMessage message);
  void send(const proto::Envelope& message) { send(CouplingMessage(message)); }

  /// Waits for the next message. Throws PeerGone when the peer disconnects, PeerTimeout when
  /// `timeout` passes (a zero or negative timeout waits forever, still noticing disconnects),
  /// lbmlsm::Error for a malformed message (not an Envelope; array frames whose number or
  /// byte length differ from what the header declares). The arrays of a step message are
  /// always in `arrays` (in frame order), whichever way the peer sent them.
  CouplingMessage receive_message(std::chrono::milliseconds timeout);
  /// receive_message() with the arrays put back into the repeated fields (a copy): for
  /// messages without arrays and for tests.
  proto::Envelope receive(std::chrono::milliseconds timeout);

  const ChannelStatistics& statistics() const { return statistics_; }
  const std::string& endpoint() const { return endpoint_; }
  const std::string& peer_name() const { return peer_name_; }

  /// Receives a message and checks its body case, turning a peer's Error into lbmlsm::Error.
  CouplingMessage expect(proto::Envelope::BodyCase body, std::chrono::milliseconds timeout);

 private:
  /// Takes in the socket monitor's events; participant side: throws lbmlsm::Error when the
  /// coupler refused our handshake.
  void poll_monitor();
  void set_curve_options(const CurveSecurity& curve);
  /// Coupler side: remembers which connection the peer's first message came on.
  void note_peer_connection(zmq::message_t& frame);

  Side side_;
  std::string endpoint_;
  std::string peer_name_;
  zmq::context_t context_;
  std::unique_ptr<CurveAuthenticator> authenticator_;  // coupler side with CURVE
  zmq::socket_t socket_;
  zmq::socket_t monitor_;
  // Coupler side: the peer is the connection its first message came on (ZMQ_SRCFD); other
  // connections (refused or probing clients) come and go without making the peer "gone".
  int peer_fd_ = -1;
  std::map<int, int> open_connections_;  // descriptor -> accepted minus disconnected
  std::string handshake_refusal_;        // participant side: why the coupler refused us
  bool curve_ = false;                   // CURVE enabled on this end
  bool handshake_done_ = false;          // participant side: a ZMTP handshake has succeeded
  std::string peer_identity_;  // coupler side: the ROUTER identity of the participant
  bool peer_connected_ = false;
  bool peer_gone_ = false;
  bool raw_arrays_ = false;
  std::unique_ptr<SharedArrayWriter> writer_;  // shared arrays on: this end's segments
  std::unique_ptr<SharedArrayReader> reader_;  // and the peer's (and those it forwards)
  ChannelStatistics statistics_;
};

/// The name of an envelope's body case ("solid_state", ...), for messages.
std::string body_name(proto::Envelope::BodyCase body);

}  // namespace lbmlsm
