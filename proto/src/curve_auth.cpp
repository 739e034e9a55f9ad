#include "lbmlsm/common/curve_auth.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdio>
#include <ctime>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm {

namespace {

constexpr std::size_t kZ85KeyLength = 40;  // Z85 text of a 32-byte CURVE key

std::atomic<int> stop_counter{0};

std::string trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string::npos) return "";
  const auto last = s.find_last_not_of(" \t\r");
  return s.substr(first, last - first + 1);
}

std::string utc_now() {
  const std::time_t now = std::time(nullptr);
  std::tm t{};
  gmtime_r(&now, &t);
  char text[32];
  std::strftime(text, sizeof text, "%H:%M:%S UTC", &t);
  return text;
}

std::string need(const std::map<std::string, std::string>& keys, const std::string& name,
                 const std::string& path) {
  const auto it = keys.find(name);
  LBMLSM_CHECK(it != keys.end(), "CURVE key file " << path << " has no " << name);
  return it->second;
}

}  // namespace

bool curve_available() { return zmq_has("curve") != 0; }

void require_curve(const std::string& what) {
  LBMLSM_CHECK(curve_available(),
               what << ": this libzmq (" << ZMQ_VERSION_MAJOR << "." << ZMQ_VERSION_MINOR << "."
                    << ZMQ_VERSION_PATCH << ") was built without CURVE (zmq_has(\"curve\") is false), so "
                    << "a tcp run cannot be authenticated and encrypted; install a libzmq with CURVE "
                       "(Debian's libzmq5 has it), use --transport ipc on one host, or run with "
                       "--insecure on a network you trust");
}

std::map<std::string, std::string> read_curve_key_file(const std::string& path) {
  // Opened first, then checked through the descriptor: what is checked is what is read.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
  LBMLSM_CHECK(fd >= 0, "cannot open CURVE key file " << path << ": " << std::strerror(errno));
  struct stat st {};
  const int stat_result = ::fstat(fd, &st);
  ::close(fd);
  LBMLSM_CHECK(stat_result == 0 && S_ISREG(st.st_mode), "CURVE key file " << path << " is not a regular file");
  LBMLSM_CHECK((st.st_mode & 077) == 0, "CURVE key file " << path << " is accessible to other users (mode "
                                                          << std::oct << (st.st_mode & 0777) << std::dec
                                                          << "): it holds a secret key; chmod 600 it");
  LBMLSM_CHECK(st.st_uid == ::geteuid(), "CURVE key file " << path << " belongs to another user (uid "
                                                           << st.st_uid << ")");
  std::ifstream in(path);
  LBMLSM_CHECK(in, "cannot read CURVE key file " << path);
  std::map<std::string, std::string> keys;
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    const std::string text = trim(line);
    if (text.empty() || text[0] == '#') continue;  // whole-line comments only: Z85 has # and =
    const auto equals = text.find('=');
    LBMLSM_CHECK(equals != std::string::npos,
                 path << ":" << number << ": expected 'name = key', got '" << text << "'");
    const std::string name = trim(text.substr(0, equals));
    const std::string key = trim(text.substr(equals + 1));
    std::uint8_t binary[32];
    LBMLSM_CHECK(key.size() == kZ85KeyLength && zmq_z85_decode(binary, key.c_str()) != nullptr,
                 path << ":" << number << ": " << name << " is not a Z85-encoded 32-byte CURVE key ("
                      << kZ85KeyLength << " characters)");
    LBMLSM_CHECK(keys.emplace(name, key).second, path << ":" << number << ": " << name << " given twice");
  }
  return keys;
}

CurveSecurity coupler_curve_security(const std::string& path, const std::string& role) {
  const auto keys = read_curve_key_file(path);
  CurveSecurity s;
  s.server_public_key = need(keys, "server-public-key", path);
  s.server_secret_key = need(keys, "server-secret-key", path);
  s.client_public_key = need(keys, role + "-public-key", path);
  return s;
}

CurveSecurity participant_curve_security(const std::string& path) {
  const auto keys = read_curve_key_file(path);
  CurveSecurity s;
  s.server_public_key = need(keys, "server-public-key", path);
  s.client_public_key = need(keys, "public-key", path);
  s.client_secret_key = need(keys, "secret-key", path);
  return s;
}

CurveAuthenticator::CurveAuthenticator(zmq::context_t& context, const std::string& admitted_public_key,
                                       std::string endpoint_name)
    : handler_(context, zmq::socket_type::rep),
      stop_sender_(context, zmq::socket_type::pair),
      stop_receiver_(context, zmq::socket_type::pair),
      endpoint_name_(std::move(endpoint_name)) {
  admitted_key_.resize(32);
  LBMLSM_CHECK(zmq_z85_decode(reinterpret_cast<std::uint8_t*>(admitted_key_.data()),
                              admitted_public_key.c_str()) != nullptr,
               "the admitted CURVE public key is not valid Z85");
  try {
    handler_.bind("inproc://zeromq.zap.01");
  } catch (const zmq::error_t& e) {
    LBMLSM_CHECK(false, "cannot start the ZAP handler: " << e.what());
  }
  const std::string stop_address = "inproc://lbmlsm-zap-stop-" + std::to_string(stop_counter.fetch_add(1));
  stop_receiver_.bind(stop_address);
  stop_sender_.connect(stop_address);
  // The sockets handed to the thread are not touched by this thread again (a thread start
  // is a full memory barrier, which is what ZeroMQ asks for when a socket changes threads).
  thread_ = std::thread([this] { serve(); });
}

CurveAuthenticator::~CurveAuthenticator() {
  try {
    stop_sender_.send(zmq::str_buffer("stop"), zmq::send_flags::none);
  } catch (const zmq::error_t&) {
  }
  if (thread_.joinable()) thread_.join();
}

void CurveAuthenticator::serve() {
  while (true) {
    zmq::pollitem_t items[] = {{handler_.handle(), 0, ZMQ_POLLIN, 0},
                               {stop_receiver_.handle(), 0, ZMQ_POLLIN, 0}};
    try {
      zmq::poll(items, 2, std::chrono::milliseconds(-1));
    } catch (const zmq::error_t&) {
      return;  // context terminated
    }
    if (items[1].revents & ZMQ_POLLIN) return;
    if (!(items[0].revents & ZMQ_POLLIN)) continue;
    std::vector<zmq::message_t> request;
    do {
      zmq::message_t frame;
      if (!handler_.recv(frame, zmq::recv_flags::none)) break;
      request.push_back(std::move(frame));
    } while (handler_.get(zmq::sockopt::rcvmore));
    answer(request);
  }
}

void CurveAuthenticator::answer(const std::vector<zmq::message_t>& request) {
  // RFC 27: version, request id, domain, address, routing id, mechanism, credentials...
  const auto text = [&](std::size_t i) {
    return i < request.size() ? request[i].to_string() : std::string();
  };
  const std::string address = text(3);
  const std::string mechanism = text(5);
  std::string reason;
  if (text(0) != "1.0") {
    reason = "malformed ZAP request";
  } else if (mechanism != "CURVE") {
    reason = "mechanism " + mechanism + " instead of CURVE";
  } else if (request.size() < 7 || request[6].to_string() != admitted_key_) {
    reason = "its CURVE public key is not the key this run made for the " + endpoint_name_;
  }
  const bool ok = reason.empty();
  if (ok) {
    admitted_.fetch_add(1);
  } else {
    record_refusal("a client at " + (address.empty() ? std::string("(unknown address)") : address) +
                   ": " + reason);
  }
  const std::string status = ok ? "200" : "400";
  const std::string status_text = ok ? "OK" : reason;
  try {
    handler_.send(zmq::buffer(std::string("1.0")), zmq::send_flags::sndmore);
    handler_.send(zmq::buffer(text(1)), zmq::send_flags::sndmore);
    handler_.send(zmq::buffer(status), zmq::send_flags::sndmore);
    handler_.send(zmq::buffer(status_text), zmq::send_flags::sndmore);
    handler_.send(zmq::buffer(std::string(ok ? "participant" : "")), zmq::send_flags::sndmore);
    handler_.send(zmq::str_buffer(""), zmq::send_flags::none);
  } catch (const zmq::error_t&) {
  }
}

void CurveAuthenticator::record_refusal(const std::string& description) {
  std::lock_guard<std::mutex> lock(mutex_);
  // A refused client that keeps reconnecting (ZeroMQ retries every 100 ms) is one line, counted.
  for (auto& refusal : refusals_) {
    if (refusal.description == description) {
      refusal.count += 1;
      return;
    }
  }
  refusals_.push_back({description, 1, utc_now()});
  std::fprintf(stderr, "coupler: refused a connection to the %s from %s\n", endpoint_name_.c_str(),
               description.c_str());
}

std::vector<std::string> CurveAuthenticator::refusals() const {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::string> lines;
  for (const auto& refusal : refusals_) {
    std::string line = refusal.description + " (at " + refusal.first_time;
    if (refusal.count > 1) line += ", " + std::to_string(refusal.count) + " attempts";
    lines.push_back(line + ")");
  }
  return lines;
}

}  // namespace lbmlsm
