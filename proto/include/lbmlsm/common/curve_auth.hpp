#pragma once
/// @file curve_auth.hpp
/// Who may join a tcp run (docs/protocol.md, Security): ZeroMQ CURVE keys and the coupler's
/// ZAP handler.
///
/// The launcher makes fresh keys for every tcp run: one pair for the coupler (the CURVE
/// server) and one per participant. Each process reads its keys from a key file that only
/// its user can read. The coupler's ZAP handler (ZeroMQ Authentication Protocol, RFC 27)
/// admits on each endpoint exactly one client public key, that of the participant the
/// endpoint is for; every other connection is refused before it can send a message, and
/// counted with its peer address so that a run that times out can name it.
///
/// Key file format: text, one `name = Z85 key` per line (40 characters, zmq_z85_encode of the
/// 32-byte key); a line starting with `#` is a comment (Z85 itself has '#' and '='). The coupler's file has server-public-key,
/// server-secret-key and one ROLE-public-key per participant (solid-public-key,
/// fluid-public-key); a participant's file has server-public-key, public-key and secret-key.
#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <zmq.hpp>

namespace lbmlsm {

/// The CURVE settings of one end of a connection; all empty = plain (no CURVE).
struct CurveSecurity {
  std::string server_public_key;  // Z85; both sides
  std::string server_secret_key;  // coupler side only
  std::string client_public_key;  // coupler: the one key it admits; participant: its own
  std::string client_secret_key;  // participant side only

  bool enabled() const { return !server_public_key.empty(); }
};

/// True when this libzmq was built with CURVE (zmq_has("curve")).
bool curve_available();

/// Throws lbmlsm::Error saying why when CURVE is unavailable (`what` names the caller).
void require_curve(const std::string& what);

/// Reads a key file: the name = key pairs, each key checked to be valid Z85 of 32 bytes.
/// Refuses (lbmlsm::Error naming the file) a file that is missing, not a regular file, or
/// readable or writable by group or others (as ssh does with its private keys), a line that
/// is not `name = key`, and a repeated name.
std::map<std::string, std::string> read_curve_key_file(const std::string& path);

/// The coupler's settings for the endpoint of `role` ("solid", "fluid") from its key file.
CurveSecurity coupler_curve_security(const std::string& path, const std::string& role);

/// A participant's settings from its key file.
CurveSecurity participant_curve_security(const std::string& path);

/// The coupler's ZAP handler for one ZeroMQ context: a ZMQ_REP socket on
/// inproc://zeromq.zap.01 answered by its own thread, admitting only CURVE clients whose
/// public key is `admitted_public_key`. It must exist before the context's server socket
/// binds (the server socket also sets ZMQ_ZAP_ENFORCE_DOMAIN, so that without a handler
/// every client is refused rather than every client admitted).
class CurveAuthenticator {
 public:
  /// `endpoint_name` names the endpoint in log lines and refusals ("solid endpoint").
  CurveAuthenticator(zmq::context_t& context, const std::string& admitted_public_key,
                     std::string endpoint_name);
  ~CurveAuthenticator();
  CurveAuthenticator(const CurveAuthenticator&) = delete;
  CurveAuthenticator& operator=(const CurveAuthenticator&) = delete;

  /// Records (and logs to stderr) a refused connection that never reached ZAP, e.g. a client
  /// without CURVE (the ZMTP handshake fails on the mechanism). Thread-safe.
  void record_refusal(const std::string& description);

  /// The refused connections so far, one line each in order (repeats of one client counted).
  /// Thread-safe.
  std::vector<std::string> refusals() const;

  /// The number of connections admitted so far.
  int admitted() const { return admitted_.load(); }

 private:
  void serve();
  void answer(const std::vector<zmq::message_t>& request);

  zmq::socket_t handler_;      // REP on inproc://zeromq.zap.01, used by the thread only
  zmq::socket_t stop_sender_;  // PAIR: the destructor wakes the thread through it
  zmq::socket_t stop_receiver_;
  std::string admitted_key_;  // 32 bytes, binary
  std::string endpoint_name_;
  struct Refusal {
    std::string description;
    int count;
    std::string first_time;
  };
  mutable std::mutex mutex_;
  std::vector<Refusal> refusals_;
  std::atomic<int> admitted_{0};
  std::thread thread_;
};

}  // namespace lbmlsm
