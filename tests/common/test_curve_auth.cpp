// CURVE on the transport (docs/protocol.md, Security): a coupler end and participant ends over
// loopback tcp in one process (separate ZeroMQ contexts, as in separate processes). The right
// keys get a message through; a wrong key or no keys get nothing through, are refused with the
// reason on both ends, and are not taken for the peer. And the key files' checks.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>

#include "lbmlsm/common/channel.hpp"
#include "lbmlsm/common/curve_auth.hpp"

using namespace lbmlsm;
using namespace std::chrono_literals;

namespace {

struct KeyPair {
  std::string public_key, secret_key;
};

KeyPair key_pair() {
  char public_key[41], secret_key[41];
  EXPECT_EQ(zmq_curve_keypair(public_key, secret_key), 0);
  return {public_key, secret_key};
}

/// A free loopback port (the kernel's choice; the tiny window until the coupler binds it is
/// acceptable in a test).
std::string loopback_endpoint() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  EXPECT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
  socklen_t length = sizeof address;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &length);
  ::close(fd);
  return "tcp://127.0.0.1:" + std::to_string(ntohs(address.sin_port));
}

/// The coupler end, bound to a free loopback port (`endpoint` is set to it). The port is the
/// kernel's choice, but another process (a test running beside this one in `ctest -j`) may
/// bind it between the probe and the bind: then a new port, up to 10 times.
std::unique_ptr<Channel> bound_coupler(const CurveSecurity& security, std::string& endpoint) {
  for (int attempt = 1;; ++attempt) {
    endpoint = loopback_endpoint();
    try {
      return std::make_unique<Channel>(Channel::Side::kCoupler, endpoint, "solid_solver", 5000ms, security);
    } catch (const Error& e) {
      if (attempt == 10 || std::string(e.what()).find("cannot bind") == std::string::npos) throw;
    }
  }
}

/// The coupler end's refusals once at least one is recorded (its events are taken in while it
/// waits; nothing may arrive meanwhile), or empty after 5 s.
std::vector<std::string> refusals_seen_by(Channel& coupler) {
  for (int i = 0; i < 50 && coupler.refused_connections().empty(); ++i)
    EXPECT_THROW(coupler.receive(100ms), PeerTimeout);  // nothing arrived, nobody "went away"
  return coupler.refused_connections();
}

proto::Envelope hello() {
  proto::Envelope e;
  e.mutable_hello()->set_role(proto::ROLE_SOLID);
  e.mutable_hello()->set_protocol_version(proto::PROTOCOL_VERSION_CURRENT);
  return e;
}

struct Keys {
  KeyPair server = key_pair(), solid = key_pair();
  CurveSecurity coupler() const { return {server.public_key, server.secret_key, solid.public_key, ""}; }
  CurveSecurity participant(const KeyPair& own) const {
    return {server.public_key, "", own.public_key, own.secret_key};
  }
};

/// A fresh private directory, removed with the object.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "lbmlsm-curve-XXXXXX").string();
    path = ::mkdtemp(pattern.data());
  }
  ~TempDir() { std::filesystem::remove_all(path); }
  std::string write(const std::string& name, const std::string& text, mode_t mode) const {
    const auto file = path / name;
    std::ofstream(file) << text;
    ::chmod(file.c_str(), mode);
    return file.string();
  }
};

}  // namespace

TEST(Curve, AvailableInThisLibzmq) { EXPECT_TRUE(curve_available()); }

TEST(Curve, RightKeysCarryAMessageAndNothingIsRefused) {
  const Keys keys;
  std::string endpoint;
  const std::unique_ptr<Channel> bound = bound_coupler(keys.coupler(), endpoint);
  Channel& coupler = *bound;
  Channel participant(Channel::Side::kParticipant, endpoint, "coupler", 5000ms, keys.participant(keys.solid));
  participant.send(hello());
  EXPECT_EQ(coupler.receive(5s).body_case(), proto::Envelope::kHello);
  proto::Envelope welcome;
  welcome.mutable_welcome()->set_protocol_version(proto::PROTOCOL_VERSION_CURRENT);
  coupler.send(welcome);
  EXPECT_EQ(participant.receive(5s).body_case(), proto::Envelope::kWelcome);
  EXPECT_TRUE(coupler.refused_connections().empty());
}

TEST(Curve, WrongKeyIsRefusedOnBothEndsAndIsNotThePeer) {
  const Keys keys;
  std::string endpoint;
  const std::unique_ptr<Channel> bound = bound_coupler(keys.coupler(), endpoint);
  Channel& coupler = *bound;
  {
    Channel intruder(Channel::Side::kParticipant, endpoint, "coupler", 5000ms, keys.participant(key_pair()));
    // The participant end is told why (an Error, not "the coupler went away"), by the send or
    // by the receive: the refusal event may arrive before the send (Channel::send polls the
    // monitor first).
    try {
      intruder.send(hello());
      intruder.receive(5s);
      FAIL() << "the intruder received a message";
    } catch (const PeerGone& e) {
      FAIL() << "refusal reported as a vanished coupler: " << e.what();
    } catch (const PeerTimeout& e) {
      FAIL() << "refusal not noticed: " << e.what();
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("refused this participant's CURVE key"), std::string::npos) << e.what();
    }
  }  // the intruder's connection closes: not the peer's disconnection
  EXPECT_THROW(coupler.receive(300ms), PeerTimeout);  // nothing arrived, nobody "went away"
  const auto refused = refusals_seen_by(coupler);
  ASSERT_EQ(refused.size(), 1u);
  EXPECT_NE(refused[0].find("a client at 127.0.0.1: its CURVE public key is not the key this run made"),
            std::string::npos)
      << refused[0];
  // The real participant, after the intruder, gets through.
  Channel participant(Channel::Side::kParticipant, endpoint, "coupler", 5000ms, keys.participant(keys.solid));
  participant.send(hello());
  EXPECT_EQ(coupler.receive(5s).body_case(), proto::Envelope::kHello);
}

TEST(Curve, PlainClientIsRefusedWithoutDeliveringAnything) {
  const Keys keys;
  std::string endpoint;
  const std::unique_ptr<Channel> bound = bound_coupler(keys.coupler(), endpoint);
  Channel& coupler = *bound;
  Channel plain(Channel::Side::kParticipant, endpoint, "coupler");
  try {
    // The send too may report the refusal: the mechanism-mismatch event can arrive before it
    // (Channel::send polls the monitor first; seen in a full ctest -j2, thrown by the send).
    plain.send(hello());
    plain.receive(5s);
    FAIL() << "the plain client received a message";
  } catch (const PeerGone& e) {
    FAIL() << "refusal reported as a vanished coupler: " << e.what();
  } catch (const PeerTimeout& e) {
    FAIL() << "refusal not noticed: " << e.what();
  } catch (const Error& e) {
    // Which of the two the client sees depends on a race between the server's close and its
    // mechanism-mismatch event; both name the cure.
    const std::string what = e.what();
    EXPECT_TRUE(what.find("uses another security mechanism") != std::string::npos ||
                what.find("a tcp run is encrypted with CURVE, start this participant with the run's "
                          "--curve-keys FILE") != std::string::npos)
        << what;
  }
  EXPECT_THROW(coupler.receive(300ms), PeerTimeout);
  const auto refused = refusals_seen_by(coupler);
  ASSERT_GE(refused.size(), 1u);
  // Either end may notice the mechanism mismatch first (a race): then this end sees the client
  // break off the handshake.
  EXPECT_TRUE(refused[0].find("a client without CURVE (plain ZMTP, no keys)") != std::string::npos ||
              refused[0].find("a client that broke off the handshake") != std::string::npos)
      << refused[0];
}

TEST(Curve, KeyFilesAreCheckedBeforeUse) {
  const TempDir dir;
  const KeyPair server = key_pair(), own = key_pair();
  const std::string text = "# comment\nserver-public-key = " + server.public_key + "\npublic-key = " +
                           own.public_key + "\nsecret-key = " + own.secret_key + "\n";
  const CurveSecurity ok = participant_curve_security(dir.write("ok.key", text, 0600));
  EXPECT_EQ(ok.server_public_key, server.public_key);
  EXPECT_EQ(ok.client_secret_key, own.secret_key);
  const auto message = [](const std::string& path) {
    try {
      participant_curve_security(path);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_NE(message(dir.write("open.key", text, 0644)).find("is accessible to other users (mode 644)"),
            std::string::npos);
  EXPECT_NE(message(dir.write("short.key", "server-public-key = abc\n", 0600)).find(":1: server-public-key is not a "
                                                                                     "Z85-encoded 32-byte CURVE key"),
            std::string::npos);
  EXPECT_NE(message(dir.write("noeq.key", "server-public-key\n", 0600)).find(":1: expected 'name = key'"),
            std::string::npos);
  EXPECT_NE(message(dir.write("partial.key", "server-public-key = " + server.public_key + "\n", 0600))
                .find("has no public-key"),
            std::string::npos);
  EXPECT_NE(message((dir.path / "missing.key").string()).find("cannot open CURVE key file"), std::string::npos);
}
