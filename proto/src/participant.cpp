#include "lbmlsm/common/participant.hpp"

#include <malloc.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "lbmlsm/common/wire_checks.hpp"

namespace lbmlsm {

CurveSecurity CouplerAddress::curve() const {
  if (curve_key_file.empty()) {
    // Plain tcp can be read and joined by anyone on the network path (docs/protocol.md).
    if (endpoint.rfind("tcp://", 0) == 0)
      std::fprintf(stderr, "warning: connecting to %s without --curve-keys: the connection is neither "
                           "authenticated nor encrypted\n", endpoint.c_str());
    return {};
  }
  return participant_curve_security(curve_key_file);
}

Participant::Participant(proto::Role role, const std::string& endpoint, std::string implementation,
                         std::vector<std::string> capabilities)
    : Participant(role, CouplerAddress{endpoint, ""}, std::move(implementation), std::move(capabilities)) {}

Participant::Participant(proto::Role role, const CouplerAddress& coupler, std::string implementation,
                         std::vector<std::string> capabilities)
    : role_(role),
      implementation_(std::move(implementation)),
      capabilities_(std::move(capabilities)),
      channel_(Channel::Side::kParticipant, coupler.endpoint, "coupler", std::chrono::milliseconds(5000),
               coupler.curve()) {}

void Participant::handshake(std::chrono::milliseconds timeout) {
  proto::Envelope hello;
  auto* h = hello.mutable_hello();
  h->set_role(role_);
  h->set_protocol_version(proto::PROTOCOL_VERSION_CURRENT);
  h->set_implementation(implementation_);
  for (const auto& c : capabilities_) h->add_capabilities(c);
  h->add_capabilities("raw_arrays");
  // Shared memory only on one host: an ipc endpoint (docs/protocol.md, "Shared-memory arrays").
  if (channel_.endpoint().rfind("ipc://", 0) == 0) h->add_capabilities("shared_arrays");
  h->set_pid(static_cast<std::int64_t>(::getpid()));
  channel_.send(hello);
  try {
    // A coupler that does not know raw arrays leaves Welcome.raw_arrays false: repeated fields.
    const proto::Welcome welcome = channel_.expect(proto::Envelope::kWelcome, timeout).envelope.welcome();
    channel_.set_raw_arrays(welcome.raw_arrays());
    channel_.set_shared_arrays(welcome.shared_arrays());
  } catch (const PeerTimeout&) {
    throw PeerTimeout("no answer from the coupler at " + channel_.endpoint() + " within " +
                      std::to_string(timeout.count() / 1000) + " s (is it running?)");
  }
}

std::optional<proto::Setup> Participant::receive_setup(std::chrono::milliseconds timeout) {
  proto::Envelope message = channel_.receive(timeout);
  // The coupler shuts everyone down when the other participant fails its handshake.
  if (message.body_case() == proto::Envelope::kShutdown) {
    send_goodbye(0);
    return std::nullopt;
  }
  if (message.body_case() == proto::Envelope::kError)
    throw Error("coupler reported an error: " + message.error().message());
  LBMLSM_CHECK(message.body_case() == proto::Envelope::kSetup,
               "protocol error: expected setup or shutdown from the coupler, got "
                   << body_name(message.body_case()));
  return message.setup();
}

void Participant::send_ready(const proto::Ready& ready) {
  proto::Envelope message;
  *message.mutable_ready() = ready;
  channel_.send(message);
}

CouplingMessage Participant::next_request() {
  const double wait_before = channel_.statistics().wait_seconds;
  const double exchange_before = channel_.statistics().exchange_seconds;
  CouplingMessage message = channel_.receive_message(std::chrono::milliseconds(0));
  const proto::Envelope& request = message.envelope;
  last_wait_ = channel_.statistics().wait_seconds - wait_before;
  last_exchange_ = channel_.statistics().exchange_seconds - exchange_before;
  if (request.body_case() == proto::Envelope::kError) {
    throw Error("coupler reported an error: " + request.error().message());
  }
  return message;
}

void Participant::send_reply(CouplingMessage& reply, proto::StepTiming* timing,
                             double compute_seconds) {
  // The reply carries this step's own timings; its send time is not known before it is sent,
  // so it is counted in the next step's exchange (the last one only in Goodbye's totals).
  const double exchange = last_exchange_ + unreported_send_seconds_;
  timing->set_compute_seconds(compute_seconds);
  timing->set_wait_seconds(last_wait_);
  timing->set_exchange_seconds(exchange);
  const double exchange_before = channel_.statistics().exchange_seconds;
  channel_.send(std::move(reply));
  unreported_send_seconds_ = channel_.statistics().exchange_seconds - exchange_before;
  totals_.set_compute_seconds(totals_.compute_seconds() + compute_seconds);
  totals_.set_wait_seconds(totals_.wait_seconds() + last_wait_);
  totals_.set_exchange_seconds(totals_.exchange_seconds() + exchange);
}

void Participant::send_error(const std::string& message, std::int64_t step) noexcept {
  try {
    proto::Envelope e;
    e.mutable_error()->set_message(message);
    e.mutable_error()->set_step(step);
    channel_.send(e);
  } catch (...) {
  }
}

void Participant::send_goodbye(std::int64_t steps) noexcept {
  try {
    proto::Envelope g;
    *g.mutable_goodbye()->mutable_totals() = totals_;
    g.mutable_goodbye()->mutable_totals()->set_exchange_seconds(totals_.exchange_seconds() + unreported_send_seconds_);
    g.mutable_goodbye()->set_steps(steps);
    channel_.send(g);
  } catch (...) {
  }
}

bool Participant::checked_step_request(const CouplingMessage& message, proto::Envelope::BodyCase body,
                                       const StepPosition& position) {
  // The request's checks (order, kind, and the NaN/Inf pass unless arrays_checked) are part of
  // receiving it: counted in this step's exchange, not left to show up as the coupler's
  // "waiting" (scripts/lbmlsm_bench.py).
  Stopwatch checking;
  const bool step = check_step_request(message, body, position);
  last_exchange_ += checking.seconds();
  return step;
}

std::optional<CouplingMessage> Participant::next_step(proto::Envelope::BodyCase body,
                                                     std::int64_t steps_done) {
  CouplingMessage message = next_request();
  if (!checked_step_request(message, body, StepPosition{steps_done, 0, false})) {  // Shutdown
    send_goodbye(steps_done);
    return std::nullopt;
  }
  return message;
}

std::optional<CouplingMessage> Participant::next_step(proto::Envelope::BodyCase body,
                                                     const StepPosition& position) {
  CouplingMessage message = next_request();
  if (!checked_step_request(message, body, position)) {  // Shutdown
    send_goodbye(position.steps_done);
    return std::nullopt;
  }
  return message;
}

void check_finite_input(const char* field, const ArrayFrame& values, std::int64_t step) {
  const long i = first_non_finite_index(values.data(), values.size());
  LBMLSM_CHECK(i < 0, "protocol error: non-finite input " << field << "[" << i << "] = " << values.data()[i]
                                                          << " (interface node " << i / 3 << ", component "
                                                          << "xyz"[i % 3] << ") at step " << step);
}

void add_participant_options(CommandLine& cli, const std::string& what) {
  cli.add_option("coupler", "ENDPOINT", "coupler endpoint to connect to (ipc://... or tcp://...)");
  cli.add_option("curve-keys", "FILE",
                 "CURVE key file of a tcp run (made by `lbmlsm run`, mode 0600; docs/protocol.md, Security)", "");
  cli.add_option("check", "SCENE", "validate SCENE's " + what + " and print the plan as JSON, then exit");
  cli.add_option("set", "FRAGMENT", "textproto fragment merged over the scene (with --check)",
                 std::nullopt, true);
  cli.add_option("connect-timeout", "SECONDS", "give up if the coupler does not answer", "60");
}

CouplerAddress coupler_address_from(const CommandLine& cli) {
  return CouplerAddress{cli.get("coupler"), cli.get("curve-keys")};
}

int run_participant(const std::string& name, proto::Role role, const CouplerAddress& coupler,
                    const std::vector<std::string>& capabilities, double connect_timeout_seconds,
                    const std::function<int(Participant&, const proto::Setup&, std::int64_t&)>& body) {
  // Keep the multi-MB message buffers of every step on the heap for reuse, as the coupler does
  // (coupler/app/main.cpp), instead of letting glibc map and unmap them per message: the fresh
  // pages' faults and clearing dominate a tcp run's encryption (ZeroMQ's CURVE copies each
  // message twice; bench/curve_overhead.py: 150 -> 27 ms CPU per paper-scale round trip).
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's maximum (64-bit)
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  std::int64_t steps_done = 0;
  std::unique_ptr<Participant> link;
  try {
    link = std::make_unique<Participant>(role, coupler, name + " " LBMLSM_VERSION, capabilities);
    const auto timeout = std::chrono::milliseconds(static_cast<long>(1000 * connect_timeout_seconds));
    link->handshake(timeout);
    // The fluid's Setup follows the solid's whole set-up (kSetupTimeoutFactor).
    const std::optional<proto::Setup> setup = link->receive_setup(
        std::chrono::milliseconds(static_cast<long>(1000 * connect_timeout_seconds * (kSetupTimeoutFactor + 1))));
    if (!setup) return kExitSuccess;  // shut down before set-up; Goodbye has been sent
    return body(*link, *setup, steps_done);
  } catch (const PeerGone& e) {
    std::fprintf(stderr, "%s: the coupler went away at step %lld: %s\n", name.c_str(),
                 static_cast<long long>(steps_done), e.what());
    return kExitPeerGone;
  } catch (const std::exception& e) {
    if (link) link->send_error(e.what(), steps_done);
    std::fprintf(stderr, "%s: error at step %lld: %s\n", name.c_str(),
                 static_cast<long long>(steps_done), e.what());
    return kExitError;
  }
}

}  // namespace lbmlsm
