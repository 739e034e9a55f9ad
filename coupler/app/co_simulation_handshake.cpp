// CoSimulation: the participants' session around the step loop (docs/protocol.md): the
// handshake (Hello → Welcome or Error), the set-up (Setup → Ready, solid first: the fluid needs
// the solid's interface nodes) and the shutdown (Shutdown → Goodbye).
#include <unistd.h>

#include <sstream>

#include "co_simulation.hpp"
#include "co_simulation_peer.hpp"
#include "lbmlsm/common/wire_checks.hpp"

namespace lbmlsm::coupler {

void CoSimulation::handshake(Peer& peer, double timeout_seconds) {
  proto::Envelope hello;
  try {
    hello = peer.channel->receive(seconds_to_ms(timeout_seconds));
  } catch (const PeerTimeout&) {
    peer.alive = false;  // never connected: nobody to shut down
    std::ostringstream s;
    s << peer.process << " did not connect to " << peer.channel->endpoint() << " within "
      << timeout_seconds << " s (was it started?)";
    const std::vector<std::string> refused = peer.channel->refused_connections();
    for (std::size_t i = 0; i < refused.size(); ++i)
      s << (i == 0 ? "; refused instead: " : "; ") << refused[i];
    throw PeerTimeout(s.str());
  }
  // Named after its Hello from here on, refused or not.
  if (hello.has_hello() && !hello.hello().implementation().empty()) {
    const std::string& implementation = hello.hello().implementation();
    peer.process = implementation.substr(0, implementation.find(' '));
    peer.channel->set_peer_name(peer.process);
  }
  auto refuse = [&](const std::string& reason) {
    proto::Envelope error;
    error.mutable_error()->set_message(reason);
    peer.channel->send(error);
    peer.alive = false;  // a refused participant exits; it owes no Goodbye
    throw Error("refused " + peer.process + ": " + reason);
  };
  if (hello.body_case() != proto::Envelope::kHello)
    refuse("protocol error: the first message must be hello, got " + body_name(hello.body_case()));
  const proto::Hello& h = hello.hello();
  if (h.protocol_version() != proto::PROTOCOL_VERSION_CURRENT) {
    refuse("protocol version " + std::to_string(h.protocol_version()) +
           " is not supported; this coupler speaks version " +
           std::to_string(proto::PROTOCOL_VERSION_CURRENT) + " (see docs/protocol.md)");
  }
  if (h.role() != peer.role) {
    refuse("connected to the " + proto::Role_Name(peer.role) + " endpoint but announced role " +
           proto::Role_Name(h.role()));
  }
  peer.implementation = h.implementation();
  peer.capabilities.assign(h.capabilities().begin(), h.capabilities().end());
  peer.last_message = "hello";
  peer.since_last_message.restart();
  proto::Envelope welcome;
  welcome.mutable_welcome()->set_protocol_version(proto::PROTOCOL_VERSION_CURRENT);
  welcome.mutable_welcome()->set_run_id(std::to_string(::getpid()));
  // Raw array frames with every participant that can (docs/protocol.md, "Raw array frames");
  // the others keep the repeated fields, and Channel converts at the edge.
  const bool raw = peer.has_capability("raw_arrays");
  welcome.mutable_welcome()->set_raw_arrays(raw);
  // Shared-memory arrays on top, on one host (docs/protocol.md, "Shared-memory arrays").
  const bool shared = !options_.no_shared_arrays && offer_shared_arrays(h, peer.channel->endpoint());
  welcome.mutable_welcome()->set_shared_arrays(shared);
  peer.channel->send(welcome);
  peer.channel->set_raw_arrays(raw);
  peer.channel->set_shared_arrays(shared);
}

void CoSimulation::setup_participants() {
  const proto::Scenario& scenario = scene_.scenario();
  // Setup → Ready of one participant: the scene, whether a fluid is present, the output
  // directory and, on a restart, the participant's own checkpoint file (docs/protocol.md).
  const auto set_up = [&](Peer& peer, proto::Envelope setup, const std::string& restart_file) {
    *setup.mutable_setup()->mutable_scenario() = scenario;
    setup.mutable_setup()->set_fluid_present(fluid_ != nullptr);
    setup.mutable_setup()->set_output_directory(options_.output_directory);
    if (restart_step_ > 0) {
      setup.mutable_setup()->set_restart_file(restart_file);
      setup.mutable_setup()->set_restart_step(restart_step_);
    }
    peer.channel->send(setup);
    peer.ready = peer.receive(proto::Envelope::kReady, seconds_to_ms(options_.connect_timeout_seconds * kSetupTimeoutFactor)).envelope.ready();
    if (trace_) trace_->record_setup(peer.role, peer.implementation, setup.setup(), peer.ready);
  };
  {
    set_up(*solid_, proto::Envelope(), restart_solid_file_);
    const auto& interface = solid_->ready.interface();
    // All three arrays and the mass before the interface is forwarded: the fluid reads 3n
    // values from each (fuzz/findings.md 1).
    check_interface_nodes(interface, solid_->process);
    LBMLSM_CHECK(fluid_ == nullptr || interface.node_ids_size() > 0,
                 "the solid reported no interface nodes although a fluid is present");
  }
  if (fluid_) {
    proto::Envelope setup;
    *setup.mutable_setup()->mutable_interface() = solid_->ready.interface();
    set_up(*fluid_, std::move(setup), restart_fluid_file_);
    const std::size_t n3 = 3 * static_cast<std::size_t>(solid_->ready.interface().node_ids_size());
    if (restart_step_ > 0) {
      LBMLSM_CHECK(forces_.size() == n3, "the checkpoint '" << options_.restart_file << "' holds "
                                                            << forces_.size() / 3 << " interface forces, the solid has "
                                                            << n3 / 3 << " interface nodes");
    } else {
      forces_ = ArrayFrame(n3);
      std::fill(forces_.data(), forces_.data() + n3, 0.0);
    }
  }
  for (Peer* peer : {solid_.get(), fluid_.get()}) {
    if (peer == nullptr) continue;
    const char* what = peer->role == proto::ROLE_SOLID ? "solid" : "fluid";
    check_finite_message(peer->role == proto::ROLE_SOLID
                             ? static_cast<const google::protobuf::Message&>(peer->ready.solid_observables())
                             : peer->ready.fluid_observables(),
                         peer->process, restart_step_, std::string(what) + " observables of the initial state");
  }
}

void CoSimulation::shutdown_participants(bool success, const std::string& reason) {
  for (Peer* peer : {solid_.get(), fluid_.get()}) {
    if (peer == nullptr || !peer->alive || !peer->channel) continue;
    try {
      proto::Envelope shutdown;
      shutdown.mutable_shutdown()->set_success(success);
      shutdown.mutable_shutdown()->set_reason(reason);
      peer->channel->send(shutdown);
    } catch (...) {
      peer->alive = false;
    }
  }
  for (Peer* peer : {solid_.get(), fluid_.get()}) {
    if (peer == nullptr || !peer->alive || !peer->channel) continue;
    try {
      // A participant may still be sending an Error; the Goodbye follows within seconds.
      proto::Envelope bye = peer->channel->receive(seconds_to_ms(kGoodbyeWaitSeconds));
      while (bye.body_case() != proto::Envelope::kGoodbye) bye = peer->channel->receive(seconds_to_ms(kGoodbyeWaitSeconds));
      peer->goodbye = bye.goodbye();
      peer->said_goodbye = true;
    } catch (...) {
      peer->alive = false;
    }
  }
}

}  // namespace lbmlsm::coupler
