#include "co_simulation.hpp"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

#include <google/protobuf/text_format.h>
#include <google/protobuf/util/message_differencer.h>

#include "breathing_report.hpp"
#include "lbmlsm/common/checkpoint_file.hpp"
#include "lbmlsm/common/participant.hpp"
#include "lbmlsm/common/scene_capabilities.hpp"
#include "lbmlsm/common/stopwatch.hpp"
#include "lbmlsm/common/wire_checks.hpp"
#include "observables_recorder.hpp"

namespace lbmlsm::coupler {

namespace {

/// How long the coupler waits for each Goodbye after Shutdown (docs/protocol.md, Shutdown).
constexpr double kGoodbyeWaitSeconds = 5.0;

volatile std::sig_atomic_t g_stop_signal = 0;
void on_signal(int signal) { g_stop_signal = signal; }

std::chrono::milliseconds seconds_to_ms(double seconds) {
  return std::chrono::milliseconds(static_cast<long long>(1000.0 * seconds));
}

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long long s = std::llround(seconds);
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%lld:%02lld:%02lld", s / 3600, (s / 60) % 60, s % 60);
  return buffer;
}


/// A scene with the fields a restart may change (the step count, the outputs) cleared.
proto::Scenario restart_invariant(proto::Scenario scenario) {
  scenario.clear_steps();
  scenario.clear_output();
  return scenario;
}

constexpr const char* kCheckpointFormat = "lbmlsm checkpoint 1";

/// The CURVE settings of the endpoint of `role`: from --curve-keys, or none (ipc, --insecure).
CurveSecurity endpoint_security(const CouplerOptions& options, const std::string& endpoint,
                                const std::string& role) {
  if (!options.curve_key_file.empty()) return coupler_curve_security(options.curve_key_file, role);
  if (endpoint.rfind("tcp://", 0) == 0) {
    LBMLSM_CHECK(options.insecure, "coupler: tcp endpoint " << endpoint << " without --curve-keys FILE: anyone "
                                   "who reaches the port could join the run as the " << role
                                   << " or read its traffic; give the run's key file (docs/protocol.md, "
                                      "Security) or --insecure");
    std::fprintf(stderr, "coupler: warning: %s is plain tcp (--insecure): not authenticated, not encrypted\n",
                 endpoint.c_str());
  }
  return {};
}

}  // namespace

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
};

std::vector<std::string> required_processes(const proto::Scenario& scenario) {
  // The solid side: the lattice spring solver, or the prescribed-motion participant.
  std::vector<std::string> processes{
      scenario.shell().model() == proto::PRESCRIBED ? "prescribed_solid" : "solid_solver"};
  if (scenario.has_fluid()) processes.push_back("fluid_solver");
  return processes;
}

CoSimulation::CoSimulation(LoadedScene scene, CouplerOptions options)
    : scene_(std::move(scene)), options_(std::move(options)) {
  if (scene_.scenario().coupling().has_implicit())
    acceleration_ = acceleration::make_acceleration(scene_.scenario().coupling().implicit());
}

CoSimulation::~CoSimulation() = default;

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
  {
    proto::Envelope setup;
    *setup.mutable_setup()->mutable_scenario() = scenario;
    setup.mutable_setup()->set_fluid_present(fluid_ != nullptr);
    setup.mutable_setup()->set_output_directory(options_.output_directory);
    if (restart_step_ > 0) {
      setup.mutable_setup()->set_restart_file(restart_solid_file_);
      setup.mutable_setup()->set_restart_step(restart_step_);
    }
    solid_->channel->send(setup);
    solid_->ready = solid_->receive(proto::Envelope::kReady, seconds_to_ms(options_.connect_timeout_seconds * kSetupTimeoutFactor)).envelope.ready();
    if (trace_) trace_->record_setup(proto::ROLE_SOLID, solid_->implementation, setup.setup(), solid_->ready);
    const auto& interface = solid_->ready.interface();
    // All three arrays and the mass before the interface is forwarded: the fluid reads 3n
    // values from each (fuzz/findings.md 1).
    check_interface_nodes(interface, solid_->process);
    LBMLSM_CHECK(fluid_ == nullptr || interface.node_ids_size() > 0,
                 "the solid reported no interface nodes although a fluid is present");
  }
  if (fluid_) {
    proto::Envelope setup;
    *setup.mutable_setup()->mutable_scenario() = scenario;
    setup.mutable_setup()->set_fluid_present(true);
    *setup.mutable_setup()->mutable_interface() = solid_->ready.interface();
    setup.mutable_setup()->set_output_directory(options_.output_directory);
    if (restart_step_ > 0) {
      setup.mutable_setup()->set_restart_file(restart_fluid_file_);
      setup.mutable_setup()->set_restart_step(restart_step_);
    }
    fluid_->channel->send(setup);
    fluid_->ready = fluid_->receive(proto::Envelope::kReady, seconds_to_ms(options_.connect_timeout_seconds * kSetupTimeoutFactor)).envelope.ready();
    if (trace_) trace_->record_setup(proto::ROLE_FLUID, fluid_->implementation, setup.setup(), fluid_->ready);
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

std::chrono::milliseconds CoSimulation::reply_timeout() const {
  // A hung participant whose I/O thread still answers heartbeats (a deadlock, an endless
  // loop) is caught by the step timeout; "auto" (< 0) allows 20 times the slowest reply so far,
  // at least kMinimumAutoStepTimeout seconds.
  const double timeout_seconds =
      options_.step_timeout_seconds >= 0
          ? options_.step_timeout_seconds
          : std::max(kMinimumAutoStepTimeout, 20.0 * slowest_reply_seconds_);
  return seconds_to_ms(timeout_seconds);
}

CouplingMessage CoSimulation::exchange_solid(std::int64_t step, int iteration, ArrayFrame forces,
                                             bool want_observables, bool checkpoint) {
  // 1. LSM iteration (Fig. 2): elastic + fluid forces, velocity Verlet.
  CouplingMessage request;
  proto::SolidStep* solid_step = request.envelope.mutable_solid_step();
  solid_step->set_step(step);
  solid_step->set_iteration(iteration);
  solid_step->set_want_observables(want_observables);
  request.arrays.push_back(std::move(forces));
  if (checkpoint) solid_step->set_checkpoint_file(participant_checkpoint(step, "solid"));
  const proto::SolidStep sent_solid_step = *solid_step;  // header only, for the trace
  solid_->send(std::move(request));
  Stopwatch waited;
  const double blocked_before = solid_->channel->statistics().wait_seconds;
  CouplingMessage state_message = solid_->receive(proto::Envelope::kSolidState, reply_timeout());
  // Blocked time only: the parsing of the reply is the channel's exchange time.
  solid_->coupler_wait_seconds += solid_->channel->statistics().wait_seconds - blocked_before;
  slowest_reply_seconds_ = std::max(slowest_reply_seconds_, waited.seconds());
  const proto::SolidState& state = state_message.envelope.solid_state();
  LBMLSM_CHECK(state.step() == step, "protocol error: solid answered step " << state.step()
                                                                           << " to a request for step " << step);
  LBMLSM_CHECK(state.iteration() == iteration, "protocol error: solid answered iteration "
                                                   << state.iteration() << " of step " << step
                                                   << " to a request for iteration " << iteration);
  solid_->add_timing(state.timing());
  if (trace_) {
    Stopwatch recording;
    trace_->record_solid(step, sent_solid_step, state, state_message.arrays[0], state_message.arrays[1],
                         solid_->coupler_wait_seconds);
    record_seconds_ += recording.seconds();
  }
  if (fluid_) {
    Stopwatch checking;
    check_solid_arrays(state_message.arrays[0], state_message.arrays[1], step, solid_->ready.interface(),
                       solid_->process);
    check_seconds_ += checking.seconds();
  }
  return state_message;
}

CouplingMessage CoSimulation::exchange_fluid(std::int64_t step, int iteration, ArrayFrame positions,
                                             ArrayFrame velocities, bool want_observables, bool checkpoint) {
  // 2. LBM iteration with the new boundary: reclassify, bounce-back, stream, collide.
  CouplingMessage fluid_request;
  proto::FluidStep* fluid_step = fluid_request.envelope.mutable_fluid_step();
  fluid_step->set_step(step);
  fluid_step->set_iteration(iteration);
  fluid_step->set_want_observables(want_observables);
  if (checkpoint) fluid_step->set_checkpoint_file(participant_checkpoint(step, "fluid"));
  const proto::FluidStep sent_fluid_step = *fluid_step;
  fluid_request.arrays.push_back(std::move(positions));
  fluid_request.arrays.push_back(std::move(velocities));
  fluid_->send(std::move(fluid_request));
  Stopwatch waited;
  const double blocked_before = fluid_->channel->statistics().wait_seconds;
  CouplingMessage forces_message = fluid_->receive(proto::Envelope::kFluidForces, reply_timeout());
  fluid_->coupler_wait_seconds += fluid_->channel->statistics().wait_seconds - blocked_before;
  slowest_reply_seconds_ = std::max(slowest_reply_seconds_, waited.seconds());
  const proto::FluidForces& forces = forces_message.envelope.fluid_forces();
  LBMLSM_CHECK(forces.iteration() == iteration,
               "protocol error: fluid answered iteration " << forces.iteration() << " of step " << forces.step()
                                                           << " to a request for iteration " << iteration);
  Stopwatch checking;
  check_fluid_forces(forces, forces_message.arrays[0], step, solid_->ready.interface(), fluid_->process);
  check_seconds_ += checking.seconds();
  fluid_->add_timing(forces.timing());
  if (trace_) {
    Stopwatch recording;
    trace_->record_fluid(step, sent_fluid_step, forces, forces_message.arrays[0], fluid_->coupler_wait_seconds);
    record_seconds_ += recording.seconds();
  }
  return forces_message;
}

void CoSimulation::record_step_observables(std::int64_t step, const proto::SolidState& state,
                                           const proto::FluidForces* forces) {
  check_finite_message(state.observables(), solid_->process, step, "observables");
  if (forces) check_finite_message(forces->observables(), fluid_->process, step, "observables");
  record_observables(step, state.observables(), forces ? &forces->observables() : nullptr);
}

void CoSimulation::advance(std::int64_t step, bool want_observables, bool checkpoint) {
  if (acceleration_) {
    advance_implicit(step, want_observables, checkpoint);
    return;
  }
  // The paper's explicit scheme (Fig. 2). The forces of step n − 1 go to the solid as the
  // frame the fluid sent (moved, not copied).
  CouplingMessage state_message =
      exchange_solid(step, 0, fluid_ ? std::move(forces_) : ArrayFrame(), want_observables, checkpoint);
  CouplingMessage forces_message;
  if (fluid_) {
    // The solid's frames, forwarded as they came (no parsing, no re-serialising).
    forces_message = exchange_fluid(step, 0, std::move(state_message.arrays[0]), std::move(state_message.arrays[1]),
                                    want_observables, checkpoint);
    // 3. Forces on the interface nodes go to the next LSM iteration.
    forces_ = std::move(forces_message.arrays[0]);
  }
  if (want_observables)
    record_step_observables(step, state_message.envelope.solid_state(),
                            fluid_ ? &forces_message.envelope.fluid_forces() : nullptr);
}

void CoSimulation::record_observables(std::int64_t step, const proto::SolidObservables& solid,
                                      const proto::FluidObservables* fluid) {
  recorder_->record(step, static_cast<double>(step), solid, fluid);
  if (scene_.scenario().output().checkpoint_every() <= 0) return;
  proto::ObservablesRow* row = history_.add_rows();
  row->set_step(step);
  row->set_time(static_cast<double>(step));
  *row->mutable_solid() = solid;
  if (fluid) *row->mutable_fluid() = *fluid;
}

std::string CoSimulation::participant_checkpoint(std::int64_t step, const std::string& role) const {
  return std::filesystem::absolute(std::filesystem::path(options_.output_directory) /
                                   ("checkpoint_" + std::to_string(step) + "." + role + ".h5"))
      .string();
}

void CoSimulation::write_checkpoint(std::int64_t step) {
  const std::string path = (std::filesystem::path(options_.output_directory) /
                            ("checkpoint_" + std::to_string(step) + ".h5")).string();
  CheckpointFile file(path, CheckpointFile::Mode::kCreate);
  file.set_attribute("format", kCheckpointFormat);
  file.set_attribute("step", step);
  file.set_attribute("protocol_version", static_cast<std::int64_t>(proto::PROTOCOL_VERSION_CURRENT));
  file.set_attribute("scene", scene_to_text(scene_.scenario()));
  file.write_bytes("coupler/scenario", scene_.scenario().SerializeAsString());
  file.write("coupler/forces", forces_.to_vector(), 3);
  file.write_bytes("coupler/observables_history", history_.SerializeAsString());
  // Implicit coupling: what later steps' accelerations depend on (Aitken's factor, IQN-ILS's
  // reused columns), so that the restarted run continues bit for bit.
  if (acceleration_) file.write("coupler/acceleration", acceleration_->saved_state(), 1);
  // The participants wrote their files before replying to this step; link them by relative
  // name, so that the checkpoint directory can be moved as a whole.
  const std::string solid_file = std::filesystem::path(participant_checkpoint(step, "solid")).filename();
  file.set_attribute("solid_file", solid_file);
  file.set_attribute("solid_process", solid_->process);
  file.link_external("solid", solid_file, "/solid");
  if (fluid_) {
    const std::string fluid_file = std::filesystem::path(participant_checkpoint(step, "fluid")).filename();
    file.set_attribute("fluid_file", fluid_file);
    file.set_attribute("fluid_process", fluid_->process);
    file.link_external("fluid", fluid_file, "/fluid");
  }
  file.close();
  checkpoints_.push_back(path);
}

void CoSimulation::read_restart() {
  const std::string& path = options_.restart_file;
  const CheckpointFile file(path, CheckpointFile::Mode::kRead);
  LBMLSM_CHECK(file.string_attribute("format") == kCheckpointFormat,
               "'" << path << "' is not a lbmlsm checkpoint (format '" << file.string_attribute("format")
                   << "'); restart from DIR/checkpoint_K.h5");
  restart_step_ = file.int_attribute("step");
  proto::Scenario saved;
  LBMLSM_CHECK(saved.ParseFromString(file.read_bytes("coupler/scenario")),
               "the checkpoint '" << path << "' holds an unreadable scene");
  google::protobuf::util::MessageDifferencer differ;
  std::string differences;
  differ.ReportDifferencesToString(&differences);
  LBMLSM_CHECK(differ.Compare(restart_invariant(saved), restart_invariant(scene_.scenario())),
               "the checkpoint '" << path << "' was written for another scene: only steps and output "
                                  << "may change on a restart; differences (checkpoint vs this scene):\n"
                                  << differences);
  LBMLSM_CHECK(scene_.scenario().steps() > restart_step_,
               "the scene asks for steps: " << scene_.scenario().steps() << ", but the checkpoint '"
                                            << path << "' is at step " << restart_step_
                                            << "; set steps beyond it to continue the run");
  const std::vector<double> forces = file.read_doubles("coupler/forces");
  if (acceleration_) acceleration_->restore_state(file.read_doubles("coupler/acceleration"));
  forces_ = ArrayFrame(forces.data(), forces.size());
  LBMLSM_CHECK(history_.ParseFromString(file.read_bytes("coupler/observables_history")),
               "the checkpoint '" << path << "' holds an unreadable observables history");
  const auto directory = std::filesystem::absolute(path).parent_path();
  restart_solid_file_ = (directory / file.string_attribute("solid_file")).string();
  LBMLSM_CHECK(std::filesystem::exists(restart_solid_file_),
               "the checkpoint '" << path << "' refers to the solid's file '" << restart_solid_file_
                                  << "', which does not exist");
  if (scene_.scenario().has_fluid()) {
    restart_fluid_file_ = (directory / file.string_attribute("fluid_file")).string();
    LBMLSM_CHECK(std::filesystem::exists(restart_fluid_file_),
                 "the checkpoint '" << path << "' refers to the fluid's file '" << restart_fluid_file_
                                    << "', which does not exist");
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

void CoSimulation::report_progress(std::int64_t step, bool final_line) {
  if (options_.quiet) return;
  const int period = scene_.scenario().output().progress_every_seconds();
  if (period <= 0 && !final_line) return;
  if (!final_line && wall_seconds_ - last_progress_ < period) return;
  last_progress_ = wall_seconds_;
  const std::int64_t total = scene_.scenario().steps();
  const double rate = wall_seconds_ > 0 ? static_cast<double>(step - restart_step_) / wall_seconds_ : 0.0;
  const double eta = rate > 0 ? static_cast<double>(total - step) / rate : NAN;
  std::fprintf(stderr, "coupler: step %lld/%lld (%5.1f %%)  %.1f steps/s  elapsed %s  ETA %s\n",
               static_cast<long long>(step), static_cast<long long>(total),
               100.0 * static_cast<double>(step) / static_cast<double>(total), rate,
               format_duration(wall_seconds_).c_str(), format_duration(eta).c_str());
}

JsonObject CoSimulation::summary(const std::string& status, const std::string& error,
                                 bool with_analysis) const {
  const proto::Scenario& scenario = scene_.scenario();
  JsonObject s;
  s.set("scene", scenario.name());
  s.set("scene_file", options_.scene_path);
  s.set("status", status);
  if (error.empty()) s.set_null("error");
  else s.set("error", error);
  std::vector<std::string> processes;
  for (const Peer* peer : {solid_.get(), fluid_.get()})
    if (peer) processes.push_back(peer->process);
  s.set("processes", processes);
  s.set("steps", static_cast<long long>(steps_done_));
  s.set("steps_requested", static_cast<long long>(scenario.steps()));
  s.set("wall_seconds", wall_seconds_);
  s.set("steps_per_second",
        wall_seconds_ > 0 ? static_cast<double>(steps_done_ - restart_step_) / wall_seconds_ : 0.0);
  if (restart_step_ > 0) {
    JsonObject restart;
    restart.set("file", options_.restart_file).set("step", static_cast<long long>(restart_step_));
    s.set("restart", restart);
  }
  s.set("checkpoints", checkpoints_);
  JsonObject last_messages;
  for (const Peer* peer : {solid_.get(), fluid_.get()})
    if (peer && status != "completed") last_messages.set(peer->process, peer->last_message);
  if (status != "completed") s.set("last_messages", last_messages);
  JsonObject timing;
  for (const Peer* peer : {solid_.get(), fluid_.get()}) {
    if (!peer) continue;
    JsonObject t;
    // Per-step reports are summed by the coupler, so they exist even if the peer died.
    t.set("compute_seconds", peer->reported.compute_seconds())
        .set("exchange_seconds", peer->reported.exchange_seconds())
        .set("wait_seconds", peer->reported.wait_seconds())
        .set("coupler_wait_seconds", peer->coupler_wait_seconds);
    if (peer->reported.compute_parts_size() > 0) {
      // Sorted by name, so that summary.json does not depend on the map's order.
      std::map<std::string, double> sorted(peer->reported.compute_parts().begin(),
                                           peer->reported.compute_parts().end());
      JsonObject parts;
      for (const auto& [name, seconds] : sorted) parts.set(name, seconds);
      t.set("compute_parts", parts);
    }
    if (peer->channel) {
      const auto& st = peer->channel->statistics();
      t.set("bytes_to_peer", static_cast<long long>(st.bytes_sent))
          .set("bytes_from_peer", static_cast<long long>(st.bytes_received))
          // How the step arrays travelled (docs/protocol.md): shared memory, raw frames, fields.
          .set("arrays", peer->channel->shared_arrays() ? "shared"
                         : peer->channel->raw_arrays()  ? "raw_frames"
                                                        : "repeated_fields");
    }
    t.set("implementation", peer->implementation);
    t.set_bool("said_goodbye", peer->said_goodbye);
    timing.set(peer->process, t);
  }
  double coupler_exchange = 0;
  for (const Peer* peer : {solid_.get(), fluid_.get()})
    if (peer && peer->channel) coupler_exchange += peer->channel->statistics().exchange_seconds;
  JsonObject coupler_timing;
  // loop_seconds: the step loop alone (wall_seconds also holds the handshake and set-up);
  // check_seconds: the NaN checks of the exchanged arrays; record_seconds: the trace hooks.
  coupler_timing.set("exchange_seconds", coupler_exchange)
      .set("check_seconds", check_seconds_)
      .set("record_seconds", record_seconds_)
      .set("loop_seconds", loop_seconds_)
      .set("loop_exchange_seconds", coupler_exchange - exchange_before_loop_);
  timing.set("coupler", coupler_timing);
  s.set("timing", timing);
  JsonObject plans;
  for (const Peer* peer : {solid_.get(), fluid_.get()}) {
    if (!peer || !peer->ready.has_plan()) continue;
    const auto& p = peer->ready.plan();
    JsonObject plan;
    plan.set("node_count", static_cast<long long>(p.node_count()))
        .set("active_node_count", static_cast<long long>(p.active_node_count()))
        .set("bond_count", static_cast<long long>(p.bond_count()))
        .set("substeps", p.substeps())
        .set("time_step", p.time_step())
        .set("max_angular_frequency", p.max_angular_frequency())
        .set("stability_limit_time_step", p.stability_limit_time_step())
        .set("memory_bytes", static_cast<long long>(p.memory_bytes()))
        .set("description", p.description());
    plans.set(peer->process, plan);
  }
  s.set("plan", plans);
  if (acceleration_) s.set("implicit_coupling", implicit_statistics_.to_json(scenario.coupling().implicit()));
  if (!with_analysis) return s;
  if (is_breathing_scene(scenario) && recorder_) {
    add_breathing_report(scenario, recorder_->times(), recorder_->mean_radial_displacement(), s);
  }
  if (is_rigid_cavity_scene(scenario) && recorder_ && !recorder_->center_density().empty()) {
    add_cavity_report(scenario, recorder_->times(), recorder_->center_density(),
                      recorder_->initial_fluid_nodes(), recorder_->initial_link_radius(), s);
  }
  return s;
}

int CoSimulation::run() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGPIPE, SIG_IGN);
  const proto::Scenario& scenario = scene_.scenario();
  std::filesystem::create_directories(options_.output_directory);
  const auto out = [&](const std::string& name) {
    return (std::filesystem::path(options_.output_directory) / name).string();
  };
  Stopwatch wall;
  std::string status = "completed", error;
  int exit_code = kExitSuccess;
  bool stepping = false;  // false while the handshake and set-up are in progress
  try {
    const auto heartbeat = seconds_to_ms(options_.heartbeat_timeout_seconds);
    solid_ = std::make_unique<Peer>();
    solid_->process = required_processes(scenario).front();
    solid_->role = proto::ROLE_SOLID;
    LBMLSM_CHECK(!options_.solid_endpoint.empty(), "coupler: --solid-endpoint is required");
    solid_->channel = std::make_unique<Channel>(Channel::Side::kCoupler, options_.solid_endpoint,
                                                solid_->process, heartbeat,
                                                endpoint_security(options_, options_.solid_endpoint, "solid"));
    if (scenario.has_fluid()) {
      LBMLSM_CHECK(!options_.fluid_endpoint.empty(),
                   "coupler: the scene has a fluid, so --fluid-endpoint is required");
      fluid_ = std::make_unique<Peer>();
      fluid_->process = "fluid_solver";
      fluid_->role = proto::ROLE_FLUID;
      fluid_->channel = std::make_unique<Channel>(Channel::Side::kCoupler, options_.fluid_endpoint,
                                                  "fluid_solver", heartbeat,
                                                  endpoint_security(options_, options_.fluid_endpoint, "fluid"));
    }
    if (!options_.restart_file.empty()) read_restart();
    try {
      handshake(*solid_, options_.connect_timeout_seconds);
    } catch (const std::exception&) {
      // Symmetric with a fluid that fails its handshake (the solid then gets Shutdown in place
      // of Setup): a fluid that connects within the Goodbye wait is welcomed and shut down, so
      // it exits 0 after its Goodbye instead of finding the coupler gone.
      if (fluid_) {
        try {
          handshake(*fluid_, kGoodbyeWaitSeconds);
        } catch (const std::exception&) {
          fluid_->alive = false;
        }
      }
      throw;
    }
    if (fluid_) handshake(*fluid_, options_.connect_timeout_seconds);
    // A scene field the participant does not implement is refused, not ignored.
    for (const Peer* peer : {solid_.get(), fluid_.get()})
      if (peer != nullptr) check_capabilities(scenario, peer->role, peer->process, peer->capabilities);
    const bool checkpointing = scenario.output().checkpoint_every() > 0;
    for (const Peer* peer : {solid_.get(), fluid_.get()}) {
      if (peer == nullptr || peer->has_capability("checkpoint")) continue;
      LBMLSM_CHECK(!checkpointing, "output.checkpoint_every = " << scenario.output().checkpoint_every()
                                                                << ", but " << peer->process
                                                                << " cannot write checkpoints (its Hello does not list "
                                                                   "the \"checkpoint\" capability)");
      LBMLSM_CHECK(restart_step_ == 0, "cannot restart: " << peer->process
                                                          << " cannot restore checkpoints (its Hello does not list "
                                                             "the \"checkpoint\" capability)");
    }
    if (!options_.trace.path.empty()) {
      // The trace holds one exchange per step, and replay rebuilds each SolidStep's forces from
      // the recorded FluidForces of the step before; implicit coupling sends several per step,
      // with relaxed forces. Refused, not recorded wrongly.
      LBMLSM_CHECK(!acceleration_, "--record: a coupling trace of an implicit run (coupling.implicit) is not "
                                   "supported: the trace format holds one exchange per step and its replay "
                                   "takes the solid's forces from the fluid's previous reply, while the "
                                   "sub-iterations exchange several times per step with relaxed forces; "
                                   "record the run without coupling.implicit, or run it without --record");
      trace_ = std::make_unique<TraceRecorder>(options_.trace, scene_to_text(scenario), scenario.steps(),
                                               fluid_ != nullptr);
    }
    setup_participants();
    if (!options_.quiet) {
      for (const Peer* peer : {solid_.get(), fluid_.get()})
        if (peer) std::fprintf(stderr, "coupler: %s: %s\n", peer->process.c_str(), peer->ready.plan().description().c_str());
    }
    summary("running", "", false).write(out("summary.json"));
    recorder_ = std::make_unique<ObservablesRecorder>(out("observables.h5"), fluid_ != nullptr,
                                                      scene_to_text(scenario), 1.0,
                                                      scenario.has_wall());
    if (restart_step_ > 0) {
      // The rows of the run up to the checkpoint, exactly as that run recorded them.
      const proto::ObservablesHistory saved = std::move(history_);
      history_.Clear();
      for (const auto& row : saved.rows())
        record_observables(row.step(), row.solid(), row.has_fluid() ? &row.fluid() : nullptr);
      steps_done_ = restart_step_;
      if (!options_.quiet)
        std::fprintf(stderr, "coupler: restarting from %s at step %lld\n", options_.restart_file.c_str(),
                     static_cast<long long>(restart_step_));
    } else {
      record_observables(0, solid_->ready.solid_observables(),
                         fluid_ ? &fluid_->ready.fluid_observables() : nullptr);
    }
    const int every = scenario.output().observables_every();
    const int checkpoint_every = scenario.output().checkpoint_every();
    stepping = true;
    for (const Peer* peer : {solid_.get(), fluid_.get()})
      if (peer) exchange_before_loop_ += peer->channel->statistics().exchange_seconds;
    Stopwatch loop;
    for (std::int64_t step = restart_step_ + 1; step <= scenario.steps(); ++step) {
      if (g_stop_signal != 0) {
        throw Error("interrupted by signal " + std::to_string(g_stop_signal) + " after step " +
                    std::to_string(steps_done_));
      }
      const bool checkpoint = checkpoint_every > 0 && step % checkpoint_every == 0;
      advance(step, step % every == 0 || step == scenario.steps(), checkpoint);
      if (checkpoint) write_checkpoint(step);
      steps_done_ = step;
      loop_seconds_ = loop.seconds();
      wall_seconds_ = wall.seconds();
      report_progress(step, false);
      // A running summary (no analysis), so that a killed coupler leaves one behind too.
      if (wall_seconds_ - last_summary_ >= kRunningSummarySeconds) {
        last_summary_ = wall_seconds_;
        summary("running", "", false).write(out("summary.json"));
      }
    }
    wall_seconds_ = wall.seconds();
    report_progress(steps_done_, true);
    shutdown_participants(true, "run completed");
  } catch (const PeerGone& e) {
    status = "failed";
    error = e.what() + std::string(" (after step ") + std::to_string(steps_done_) + ")";
    exit_code = kExitPeerGone;
  } catch (const std::exception& e) {
    status = g_stop_signal != 0 ? "interrupted" : "failed";
    error = e.what();
    exit_code = g_stop_signal != 0 ? kExitInterrupted : kExitError;
  }
  if (exit_code != kExitSuccess) {
    shutdown_participants(false, error);
    // "at step S": the step in progress; a failure in the handshake or set-up names no step.
    const std::string when = stepping ? "at step " + std::to_string(steps_done_ + 1)
                                      : "before the first step (" + std::to_string(steps_done_) +
                                            " steps done)";
    std::fprintf(stderr, "coupler: run %s %s: %s\n", status.c_str(), when.c_str(), error.c_str());
  }
  wall_seconds_ = wall.seconds();
  try {
    if (recorder_) recorder_->flush();
    if (trace_) trace_->close(status, error);
    JsonObject s = summary(status, error);
    s.write(out("summary.json"));
    if (exit_code == kExitSuccess && !options_.quiet) {
      std::fprintf(stderr, "coupler: %lld steps in %.2f s (%.1f steps/s); wrote %s and %s\n",
                   static_cast<long long>(steps_done_), wall_seconds_,
                   steps_done_ / std::max(wall_seconds_, 1e-9), out("observables.h5").c_str(),
                   out("summary.json").c_str());
      if (acceleration_)
        std::fprintf(stderr, "coupler: implicit coupling (%s): %lld iterations in %lld steps (%.2f per step), "
                             "%lld steps not converged\n",
                     acceleration_->name().c_str(), static_cast<long long>(implicit_statistics_.iterations()),
                     static_cast<long long>(implicit_statistics_.steps()),
                     implicit_statistics_.steps() > 0 ? static_cast<double>(implicit_statistics_.iterations()) /
                                                            static_cast<double>(implicit_statistics_.steps())
                                                      : 0.0,
                     static_cast<long long>(implicit_statistics_.unconverged_steps()));
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "coupler: cannot write the outputs: %s\n", e.what());
    if (exit_code == kExitSuccess) exit_code = kExitError;
  }
  return exit_code;
}

}  // namespace lbmlsm::coupler
