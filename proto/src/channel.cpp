#include "lbmlsm/common/channel.hpp"

#include <unistd.h>

#include <atomic>
#include <cstring>
#include <sstream>

#include "lbmlsm/common/stopwatch.hpp"
#include "lbmlsm/common/wire_checks.hpp"

// A draft option in zmq.h 4.3, but implemented (and set-able) in Debian's libzmq 4.3.4.
#ifndef ZMQ_ZAP_ENFORCE_DOMAIN
#define ZMQ_ZAP_ENFORCE_DOMAIN 93
#endif

namespace lbmlsm {

namespace {
// How a gone peer is reported, whether a receive or a send notices it first (the kill and the
// next send race): one wording, so that users and tests see the same words either way.
constexpr const char* kGoneWords =
    "disconnected (process ended, was killed, or stopped answering heartbeats)";
}  // namespace


namespace {
std::atomic<int> monitor_counter{0};
}

std::string body_name(proto::Envelope::BodyCase body) {
  if (body == proto::Envelope::BODY_NOT_SET) return "(empty envelope)";
  const auto* field = proto::Envelope::descriptor()->FindFieldByNumber(static_cast<int>(body));
  return field != nullptr ? field->name() : "(unknown message " + std::to_string(body) + ")";
}

Channel::Channel(Side side, const std::string& endpoint, std::string peer_name,
                 std::chrono::milliseconds heartbeat_timeout, const CurveSecurity& curve)
    : side_(side), endpoint_(endpoint), peer_name_(std::move(peer_name)), context_(1) {
  socket_ = zmq::socket_t(context_, side == Side::kCoupler ? zmq::socket_type::router
                                                           : zmq::socket_type::dealer);
  socket_.set(zmq::sockopt::linger, 2000);  // deliver a last Goodbye/Error, bounded
  // ZMTP heartbeats: answered by the I/O thread even while the peer computes.
  socket_.set(zmq::sockopt::heartbeat_ivl, 1000);
  socket_.set(zmq::sockopt::heartbeat_timeout, static_cast<int>(heartbeat_timeout.count()));
  socket_.set(zmq::sockopt::heartbeat_ttl, static_cast<int>(heartbeat_timeout.count()));
  if (side == Side::kCoupler) socket_.set(zmq::sockopt::router_mandatory, 1);
  curve_ = curve.enabled();
  if (curve_) set_curve_options(curve);

  const std::string monitor_address =
      "inproc://lbmlsm-monitor-" + std::to_string(monitor_counter.fetch_add(1));
  LBMLSM_CHECK(zmq_socket_monitor(socket_.handle(), monitor_address.c_str(),
                                  ZMQ_EVENT_ACCEPTED | ZMQ_EVENT_CONNECTED | ZMQ_EVENT_DISCONNECTED |
                                      ZMQ_EVENT_HANDSHAKE_SUCCEEDED | ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL |
                                      ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL |
                                      ZMQ_EVENT_HANDSHAKE_FAILED_AUTH) == 0,
               "cannot monitor ZeroMQ socket: " << zmq_strerror(zmq_errno()));
  monitor_ = zmq::socket_t(context_, zmq::socket_type::pair);
  monitor_.connect(monitor_address);
  try {
    if (side == Side::kCoupler) {
      socket_.bind(endpoint);
    } else {
      socket_.connect(endpoint);
    }
  } catch (const zmq::error_t& e) {
    LBMLSM_CHECK(false, "cannot " << (side == Side::kCoupler ? "bind" : "connect to")
                                  << " endpoint '" << endpoint << "': " << e.what());
  }
}

void Channel::set_curve_options(const CurveSecurity& curve) {
  // Set before bind/connect: ZeroMQ applies security options to the connections made after.
  const auto binary = [](const std::string& z85) {
    std::string key(32, '\0');
    LBMLSM_CHECK(zmq_z85_decode(reinterpret_cast<std::uint8_t*>(key.data()), z85.c_str()) != nullptr,
                 "invalid Z85 CURVE key");
    return key;
  };
  const auto set = [&](int option, const std::string& value, const char* name) {
    LBMLSM_CHECK(zmq_setsockopt(socket_.handle(), option, value.data(), value.size()) == 0,
                 "cannot set " << name << ": " << zmq_strerror(zmq_errno()));
  };
  require_curve(side_ == Side::kCoupler ? "coupler" : peer_name_ + " connection");
  if (side_ == Side::kCoupler) {
    // The ZAP handler first: with ZMQ_ZAP_ENFORCE_DOMAIN a missing handler refuses everyone
    // (libzmq's default would admit any client that knows the server key).
    const std::string role_endpoint = peer_name_ + " endpoint";
    authenticator_ = std::make_unique<CurveAuthenticator>(context_, curve.client_public_key, role_endpoint);
    const int one = 1;
    LBMLSM_CHECK(zmq_setsockopt(socket_.handle(), ZMQ_CURVE_SERVER, &one, sizeof one) == 0,
                 "cannot make the socket a CURVE server: " << zmq_strerror(zmq_errno()));
    set(ZMQ_CURVE_SECRETKEY, binary(curve.server_secret_key), "ZMQ_CURVE_SECRETKEY");
    set(ZMQ_ZAP_DOMAIN, "lbmlsm", "ZMQ_ZAP_DOMAIN");
    LBMLSM_CHECK(zmq_setsockopt(socket_.handle(), ZMQ_ZAP_ENFORCE_DOMAIN, &one, sizeof one) == 0,
                 "cannot set ZMQ_ZAP_ENFORCE_DOMAIN: " << zmq_strerror(zmq_errno()));
  } else {
    set(ZMQ_CURVE_SERVERKEY, binary(curve.server_public_key), "ZMQ_CURVE_SERVERKEY");
    set(ZMQ_CURVE_PUBLICKEY, binary(curve.client_public_key), "ZMQ_CURVE_PUBLICKEY");
    set(ZMQ_CURVE_SECRETKEY, binary(curve.client_secret_key), "ZMQ_CURVE_SECRETKEY");
  }
}

std::vector<std::string> Channel::refused_connections() const {
  return authenticator_ ? authenticator_->refusals() : std::vector<std::string>{};
}

void Channel::note_peer_connection(zmq::message_t& frame) {
  if (side_ != Side::kCoupler || peer_fd_ >= 0) return;
  // Every event of connections older than this message is already queued on the monitor
  // (libzmq emits DISCONNECTED before it closes, hence before the descriptor can be reused):
  // take them in first, so that a refused client's disconnection on the same descriptor
  // number is not mistaken for the peer's.
  poll_monitor();
  peer_fd_ = zmq_msg_get(frame.handle(), ZMQ_SRCFD);
  if (peer_fd_ >= 0 && open_connections_[peer_fd_] <= 0) peer_gone_ = true;  // already left
}

Channel::~Channel() {
  zmq_socket_monitor(socket_.handle(), nullptr, 0);
  // libzmq leaves the file of a bound ipc endpoint behind: the binding side removes it (the
  // launcher then removes its directory; docs/protocol.md, Topology).
  if (side_ == Side::kCoupler && endpoint_.rfind("ipc://", 0) == 0) ::unlink(endpoint_.substr(6).c_str());
}

void Channel::poll_monitor() {
  while (true) {
    zmq::message_t event;
    if (!monitor_.recv(event, zmq::recv_flags::dontwait)) {
      // Refused by the coupler: say why, rather than wait or report it gone.
      if (!handshake_refusal_.empty()) throw Error(handshake_refusal_);
      return;
    }
    zmq::message_t address;
    (void)monitor_.recv(address, zmq::recv_flags::dontwait);
    if (event.size() < 6) continue;
    std::uint16_t id = 0;
    std::int32_t value = 0;  // the descriptor, or the handshake's error code
    std::memcpy(&id, event.data(), sizeof id);
    std::memcpy(&value, static_cast<const char*>(event.data()) + sizeof id, sizeof value);
    if (side_ == Side::kCoupler) {
      // Several clients may connect to a bound endpoint; only the peer's own connection counts.
      if (id == ZMQ_EVENT_ACCEPTED) {
        open_connections_[value] += 1;
      } else if (id == ZMQ_EVENT_DISCONNECTED) {
        open_connections_[value] -= 1;
        if (value == peer_fd_) peer_gone_ = true;
      } else if (id == ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL && authenticator_) {
        // A refusal by the ZAP handler is recorded there, with the peer's address; these never
        // reach it (no address is known here).
        authenticator_->record_refusal(
            value == ZMQ_PROTOCOL_ERROR_ZMTP_MECHANISM_MISMATCH
                ? "a client without CURVE (plain ZMTP, no keys): security mechanism mismatch"
            : value == ZMQ_PROTOCOL_ERROR_ZMTP_CRYPTOGRAPHIC
                ? "a CURVE client whose handshake could not be decrypted (it does not have this run's "
                  "server key)"
                : "a client whose CURVE handshake failed (ZMTP protocol error " + std::to_string(value) + ")");
      } else if (id == ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL && authenticator_) {
        // E.g. a client without CURVE that noticed the mechanism mismatch before this end did.
        authenticator_->record_refusal("a client that broke off the handshake (no CURVE, or not this run's keys)");
      }
    } else if (id == ZMQ_EVENT_ACCEPTED || id == ZMQ_EVENT_CONNECTED) {
      peer_connected_ = true;
    } else if (id == ZMQ_EVENT_HANDSHAKE_SUCCEEDED) {
      handshake_done_ = true;
    } else if (id == ZMQ_EVENT_DISCONNECTED && peer_connected_) {
      // Over tcp, a coupler that closes the connection before any handshake completed refused
      // it (the mechanism-mismatch event may be lost in the race with the close); the coupler
      // itself has not gone away.
      const bool refused = !handshake_done_ && endpoint_.rfind("tcp://", 0) == 0;
      if (refused && handshake_refusal_.empty()) {
        handshake_refusal_ = "the coupler at " + endpoint_ + " closed the connection before the ZMTP handshake " +
                             (curve_ ? std::string("completed: the server key in --curve-keys is not this run's "
                                                   "coupler's")
                                     : std::string("completed: a tcp run is encrypted with CURVE, start this "
                                                   "participant with the run's --curve-keys FILE (or both sides "
                                                   "--insecure)"));
      } else if (!refused) {
        peer_gone_ = true;
      }
    } else if (id == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH && handshake_refusal_.empty()) {
      handshake_refusal_ = "the coupler at " + endpoint_ + " refused this participant's CURVE key (ZAP status " +
                           std::to_string(value) + "): start it with this run's --curve-keys file";
    } else if (id == ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL && curve_ && handshake_refusal_.empty()) {
      // What a client with the wrong server key sees: the coupler cannot decrypt its HELLO.
      handshake_refusal_ = "the coupler at " + endpoint_ + " closed the connection during the CURVE "
                           "handshake: the server key in --curve-keys is not this run's coupler's";
    } else if (id == ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL && handshake_refusal_.empty()) {
      handshake_refusal_ =
          value == ZMQ_PROTOCOL_ERROR_ZMTP_MECHANISM_MISMATCH
              ? "the coupler at " + endpoint_ + " uses another security mechanism: a tcp run is encrypted "
                                                "with CURVE, start this participant with the run's --curve-keys "
                                                "FILE (or both sides --insecure)"
              : "the CURVE handshake with the coupler at " + endpoint_ + " failed (ZMTP protocol error " +
                    std::to_string(value) + "): is the --curve-keys file this run's?";
    }
  }
}

void Channel::set_shared_arrays(bool shared) {
  if (!shared) {
    writer_.reset();
    reader_.reset();
    return;
  }
  raw_arrays_ = true;
  const std::string directory = ipc_directory(endpoint_);
  LBMLSM_CHECK(!directory.empty(), "shared arrays need an ipc endpoint, not " << endpoint_);
  // One writer per end: NAME.sock.coupler-PID / NAME.sock.participant-PID, .gGENERATION.shm.
  const std::string socket_file = endpoint_.substr(endpoint_.rfind('/') == std::string::npos
                                                       ? 6 : endpoint_.rfind('/') + 1);
  writer_ = std::make_unique<SharedArrayWriter>(
      directory, socket_file + (side_ == Side::kCoupler ? ".coupler-" : ".participant-") + std::to_string(::getpid()));
  reader_ = std::make_unique<SharedArrayReader>(directory);
}

ArrayFrame Channel::new_array(std::size_t values) {
  return writer_ ? writer_->allocate(values) : ArrayFrame(values);
}

void Channel::reserve_arrays(std::size_t values, std::size_t arrays) {
  if (writer_) writer_->reserve(values, arrays);
}

void Channel::send(CouplingMessage message) {
  Stopwatch clock;
  poll_monitor();
  const std::string what = body_name(message.envelope.body_case());
  if (peer_gone_) throw PeerGone("cannot send " + what + " to " + peer_name_ + ": it has " + kGoneWords);
  std::int64_t shared_bytes = 0;
  if (raw_arrays_) {
    arrays_from_fields(message);  // a message built with repeated fields: into frames
    LBMLSM_ASSERT(message.arrays.size() == array_field_names(message.envelope.body_case()).size());
    declare_array_values(message.envelope, message.arrays);
    if (writer_ && !message.arrays.empty()) {
      // Only the descriptors travel; the data is in place (written before this point, the
      // sequence word stamped with release order, docs/protocol.md, "Shared-memory arrays").
      for (const proto::SharedArray& d : writer_->place_message(message.arrays)) {
        *message.envelope.add_shared_arrays() = d;
        shared_bytes += static_cast<std::int64_t>(d.length());
      }
      message.arrays.clear();
    }
  } else {
    arrays_to_fields(message);
  }
  std::string bytes;
  LBMLSM_CHECK(message.envelope.SerializeToString(&bytes), "cannot serialise " << what);
  std::int64_t sent = static_cast<std::int64_t>(bytes.size()) + shared_bytes;
  try {
    if (side_ == Side::kCoupler) {
      LBMLSM_ASSERT(!peer_identity_.empty());
      socket_.send(zmq::buffer(peer_identity_), zmq::send_flags::sndmore);
    }
    zmq::message_t frame(bytes.data(), bytes.size());
    socket_.send(frame, message.arrays.empty() ? zmq::send_flags::none : zmq::send_flags::sndmore);
    for (std::size_t k = 0; k < message.arrays.size(); ++k) {
      sent += static_cast<std::int64_t>(message.arrays[k].message().size());
      // The frame's buffer is handed to ZeroMQ as it is (zero copy in this process).
      socket_.send(message.arrays[k].message(),
                   k + 1 < message.arrays.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
    }
  } catch (const zmq::error_t& e) {
    // A send that fails because the peer has just gone (the ROUTER's "host unreachable") says
    // so in the same words as a receive that finds it gone.
    poll_monitor();
    if (peer_gone_)
      throw PeerGone("cannot send " + what + " to " + peer_name_ + ": it has " + kGoneWords);
    throw PeerGone("cannot send " + what + " to " + peer_name_ + ": " + e.what());
  }
  statistics_.bytes_sent += sent;
  statistics_.messages_sent += 1;
  statistics_.exchange_seconds += clock.seconds();
}

CouplingMessage Channel::receive_message(std::chrono::milliseconds timeout) {
  Stopwatch waiting;
  const bool forever = timeout.count() <= 0;
  while (true) {
    poll_monitor();
    if (peer_gone_) {
      // A message the peer sent before it disconnected (its Goodbye or Error) is still queued:
      // deliver it; only an empty queue means the peer is gone.
      zmq::pollitem_t queued[] = {{socket_.handle(), 0, ZMQ_POLLIN, 0}};
      zmq::poll(queued, 1, std::chrono::milliseconds(0));
      if (queued[0].revents & ZMQ_POLLIN) break;
      statistics_.wait_seconds += waiting.seconds();
      throw PeerGone(peer_name_ + " " + kGoneWords);
    }
    zmq::pollitem_t items[] = {{socket_.handle(), 0, ZMQ_POLLIN, 0},
                               {monitor_.handle(), 0, ZMQ_POLLIN, 0}};
    long slice = 200;  // ms; also bounds how late a disconnect is noticed
    if (!forever) {
      const double left_ms = static_cast<double>(timeout.count()) - 1000.0 * waiting.seconds();
      if (left_ms <= 0) {
        statistics_.wait_seconds += waiting.seconds();
        std::ostringstream s;
        s << "no message from " << peer_name_ << " within " << timeout.count() / 1000.0 << " s";
        throw PeerTimeout(s.str());
      }
      slice = std::min<long>(slice, static_cast<long>(left_ms) + 1);
    }
    zmq::poll(items, 2, std::chrono::milliseconds(slice));
    if (items[0].revents & ZMQ_POLLIN) break;
  }
  statistics_.wait_seconds += waiting.seconds();

  Stopwatch clock;
  zmq::message_t frame;
  if (side_ == Side::kCoupler) {
    zmq::message_t identity;
    (void)socket_.recv(identity);
    std::string id(static_cast<const char*>(identity.data()), identity.size());
    if (peer_identity_.empty()) peer_identity_ = id;
    LBMLSM_CHECK(id == peer_identity_, "a second process connected to the " << peer_name_
                                                                            << " endpoint " << endpoint_);
  }
  (void)socket_.recv(frame);
  note_peer_connection(frame);  // the payload: the identity frame does not carry ZMQ_SRCFD
  std::vector<zmq::message_t> extra;
  while (socket_.get(zmq::sockopt::rcvmore)) {
    extra.emplace_back();
    (void)socket_.recv(extra.back());
  }
  std::int64_t received = 0;
  // Shared arrays: the writer's stores are ordered before its send (release); ours after this
  // receipt (acquire), so the bytes the descriptors name are complete when read.
  std::atomic_thread_fence(std::memory_order_acquire);
  CouplingMessage message = decode_coupling_message(frame, std::move(extra), peer_name_, received, reader_.get());
  if (writer_) writer_->peer_answered();
  statistics_.bytes_received += received;
  statistics_.messages_received += 1;
  statistics_.exchange_seconds += clock.seconds();
  return message;
}

proto::Envelope Channel::receive(std::chrono::milliseconds timeout) {
  CouplingMessage message = receive_message(timeout);
  arrays_to_fields(message);
  return std::move(message.envelope);
}

CouplingMessage Channel::expect(proto::Envelope::BodyCase body, std::chrono::milliseconds timeout) {
  CouplingMessage received = receive_message(timeout);
  const proto::Envelope& message = received.envelope;
  if (message.body_case() == proto::Envelope::kError) {
    std::ostringstream s;
    s << peer_name_ << " reported an error";
    if (message.error().step() > 0) s << " at step " << message.error().step();
    s << ": " << message.error().message();
    throw Error(s.str());
  }
  LBMLSM_CHECK(message.body_case() == body, "protocol error: expected " << body_name(body)
                                                                         << " from " << peer_name_
                                                                         << ", got "
                                                                         << body_name(message.body_case()));
  return received;
}

}  // namespace lbmlsm
