#include "co_simulation.hpp"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "breathing_report.hpp"
#include "lbmlsm/common/participant.hpp"
#include "lbmlsm/common/stopwatch.hpp"
#include "observables_recorder.hpp"

namespace lbmlsm::coupler {

namespace {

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

/// Refuses non-finite observables: a NaN means the run is garbage from here on.
void check_finite(double value, const char* name, std::int64_t step, const std::string& who) {
  LBMLSM_CHECK(std::isfinite(value), who << " reported a non-finite " << name << " (" << value
                                         << ") at step " << step
                                         << "; the run is numerically unstable");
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
  double coupler_wait_seconds = 0;  // coupler blocked on this peer's replies
};

std::vector<std::string> required_processes(const proto::Scenario& scenario) {
  // The solid side: the lattice spring solver, or the prescribed-motion participant.
  std::vector<std::string> processes{
      scenario.shell().model() == proto::PRESCRIBED ? "prescribed_solid" : "solid_solver"};
  if (scenario.has_fluid()) processes.push_back("fluid_solver");
  return processes;
}

CoSimulation::CoSimulation(LoadedScene scene, CouplerOptions options)
    : scene_(std::move(scene)), options_(std::move(options)) {}

CoSimulation::~CoSimulation() = default;

void CoSimulation::handshake(Peer& peer) {
  proto::Envelope hello;
  try {
    hello = peer.channel->receive(seconds_to_ms(options_.connect_timeout_seconds));
  } catch (const PeerTimeout&) {
    throw PeerTimeout(peer.process + " did not connect to " + peer.channel->endpoint() +
                      " within " + std::to_string(options_.connect_timeout_seconds) +
                      " s (was it started?)");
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
  if (!h.implementation().empty()) peer.process = h.implementation().substr(0, h.implementation().find(' '));
  proto::Envelope welcome;
  welcome.mutable_welcome()->set_protocol_version(proto::PROTOCOL_VERSION_CURRENT);
  welcome.mutable_welcome()->set_run_id(std::to_string(::getpid()));
  peer.channel->send(welcome);
}

void CoSimulation::setup_participants() {
  const proto::Scenario& scenario = scene_.scenario();
  {
    proto::Envelope setup;
    *setup.mutable_setup()->mutable_scenario() = scenario;
    setup.mutable_setup()->set_fluid_present(fluid_ != nullptr);
    setup.mutable_setup()->set_output_directory(options_.output_directory);
    solid_->channel->send(setup);
    solid_->ready = solid_->channel->expect(proto::Envelope::kReady, seconds_to_ms(options_.connect_timeout_seconds * 10)).ready();
    if (trace_) trace_->record_setup(proto::ROLE_SOLID, solid_->implementation, setup.setup(), solid_->ready);
    const auto& interface = solid_->ready.interface();
    LBMLSM_CHECK(interface.reference_positions_size() == 3 * interface.node_ids_size(),
                 "protocol error: solid interface has " << interface.node_ids_size() << " ids but "
                                                        << interface.reference_positions_size()
                                                        << " reference coordinates");
    LBMLSM_CHECK(fluid_ == nullptr || interface.node_ids_size() > 0,
                 "the solid reported no interface nodes although a fluid is present");
  }
  if (fluid_) {
    proto::Envelope setup;
    *setup.mutable_setup()->mutable_scenario() = scenario;
    setup.mutable_setup()->set_fluid_present(true);
    *setup.mutable_setup()->mutable_interface() = solid_->ready.interface();
    setup.mutable_setup()->set_output_directory(options_.output_directory);
    fluid_->channel->send(setup);
    fluid_->ready = fluid_->channel->expect(proto::Envelope::kReady, seconds_to_ms(options_.connect_timeout_seconds * 10)).ready();
    if (trace_) trace_->record_setup(proto::ROLE_FLUID, fluid_->implementation, setup.setup(), fluid_->ready);
    forces_.assign(3 * static_cast<std::size_t>(solid_->ready.interface().node_ids_size()), 0.0);
  }
}

void CoSimulation::advance(std::int64_t step, bool want_observables) {
  const auto reply_timeout = seconds_to_ms(options_.step_timeout_seconds);
  // 1. LSM iteration (Fig. 2): elastic + fluid forces, velocity Verlet.
  proto::Envelope request;
  proto::SolidStep* solid_step = request.mutable_solid_step();
  solid_step->set_step(step);
  solid_step->set_want_observables(want_observables);
  if (fluid_) solid_step->mutable_fluid_forces()->Add(forces_.begin(), forces_.end());
  solid_->channel->send(request);
  Stopwatch waited;
  proto::Envelope state_message = solid_->channel->expect(proto::Envelope::kSolidState, reply_timeout);
  solid_->coupler_wait_seconds += waited.seconds();
  const proto::SolidState& state = state_message.solid_state();
  LBMLSM_CHECK(state.step() == step, "protocol error: solid answered step " << state.step()
                                                                           << " to a request for step " << step);
  const auto& t = state.timing();
  solid_->reported.set_compute_seconds(solid_->reported.compute_seconds() + t.compute_seconds());
  solid_->reported.set_exchange_seconds(solid_->reported.exchange_seconds() + t.exchange_seconds());
  solid_->reported.set_wait_seconds(solid_->reported.wait_seconds() + t.wait_seconds());
  if (trace_) trace_->record_solid(step, request.solid_step(), state, solid_->coupler_wait_seconds);

  const proto::FluidObservables* fluid_observables = nullptr;
  proto::Envelope forces_message;
  if (fluid_) {
    // 2. LBM iteration with the new boundary: reclassify, bounce-back, stream, collide.
    const int n3 = 3 * solid_->ready.interface().node_ids_size();
    LBMLSM_CHECK(state.positions_size() == n3 && state.velocities_size() == n3,
                 "protocol error: solid sent " << state.positions_size() << " positions and "
                                               << state.velocities_size() << " velocities for "
                                               << n3 / 3 << " interface nodes at step " << step);
    proto::Envelope fluid_request;
    proto::FluidStep* fluid_step = fluid_request.mutable_fluid_step();
    fluid_step->set_step(step);
    fluid_step->set_want_observables(want_observables);
    *fluid_step->mutable_positions() = state.positions();
    *fluid_step->mutable_velocities() = state.velocities();
    fluid_->channel->send(fluid_request);
    waited.restart();
    forces_message = fluid_->channel->expect(proto::Envelope::kFluidForces, reply_timeout);
    fluid_->coupler_wait_seconds += waited.seconds();
    const proto::FluidForces& forces = forces_message.fluid_forces();
    LBMLSM_CHECK(forces.step() == step, "protocol error: fluid answered step " << forces.step()
                                                                              << " to a request for step " << step);
    LBMLSM_CHECK(forces.forces_size() == n3, "protocol error: fluid sent " << forces.forces_size()
                                                                           << " force values, expected " << n3);
    // 3. Forces on the interface nodes go to the next LSM iteration.
    std::copy(forces.forces().begin(), forces.forces().end(), forces_.begin());
    const auto& ft = forces.timing();
    fluid_->reported.set_compute_seconds(fluid_->reported.compute_seconds() + ft.compute_seconds());
    fluid_->reported.set_exchange_seconds(fluid_->reported.exchange_seconds() + ft.exchange_seconds());
    fluid_->reported.set_wait_seconds(fluid_->reported.wait_seconds() + ft.wait_seconds());
    if (trace_) trace_->record_fluid(step, *fluid_step, forces, fluid_->coupler_wait_seconds);
    fluid_observables = &forces.observables();
  }
  if (want_observables) {
    const auto& o = state.observables();
    check_finite(o.mean_radial_displacement(), "mean_radial_displacement", step, solid_->process);
    check_finite(o.kinetic_energy(), "kinetic_energy", step, solid_->process);
    check_finite(o.elastic_energy(), "elastic_energy", step, solid_->process);
    if (fluid_observables) check_finite(fluid_observables->fluid_mass(), "fluid_mass", step, fluid_->process);
    recorder_->record(step, static_cast<double>(step), o, fluid_observables);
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
      proto::Envelope bye = peer->channel->receive(seconds_to_ms(5.0));
      while (bye.body_case() != proto::Envelope::kGoodbye) bye = peer->channel->receive(seconds_to_ms(5.0));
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
  const double rate = wall_seconds_ > 0 ? static_cast<double>(step) / wall_seconds_ : 0.0;
  const double eta = rate > 0 ? static_cast<double>(total - step) / rate : NAN;
  std::fprintf(stderr, "coupler: step %lld/%lld (%5.1f %%)  %.1f steps/s  elapsed %s  ETA %s\n",
               static_cast<long long>(step), static_cast<long long>(total),
               100.0 * static_cast<double>(step) / static_cast<double>(total), rate,
               format_duration(wall_seconds_).c_str(), format_duration(eta).c_str());
}

JsonObject CoSimulation::summary(const std::string& status, const std::string& error) const {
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
  s.set("steps_per_second", wall_seconds_ > 0 ? static_cast<double>(steps_done_) / wall_seconds_ : 0.0);
  JsonObject timing;
  for (const Peer* peer : {solid_.get(), fluid_.get()}) {
    if (!peer) continue;
    JsonObject t;
    // Per-step reports are summed by the coupler, so they exist even if the peer died.
    t.set("compute_seconds", peer->reported.compute_seconds())
        .set("exchange_seconds", peer->reported.exchange_seconds())
        .set("wait_seconds", peer->reported.wait_seconds())
        .set("coupler_wait_seconds", peer->coupler_wait_seconds);
    if (peer->channel) {
      const auto& st = peer->channel->statistics();
      t.set("bytes_to_peer", static_cast<long long>(st.bytes_sent))
          .set("bytes_from_peer", static_cast<long long>(st.bytes_received));
    }
    t.set("implementation", peer->implementation);
    t.set_bool("said_goodbye", peer->said_goodbye);
    timing.set(peer->process, t);
  }
  double coupler_exchange = 0;
  for (const Peer* peer : {solid_.get(), fluid_.get()})
    if (peer && peer->channel) coupler_exchange += peer->channel->statistics().exchange_seconds;
  JsonObject coupler_timing;
  coupler_timing.set("exchange_seconds", coupler_exchange);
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
  try {
    const auto heartbeat = seconds_to_ms(options_.heartbeat_timeout_seconds);
    solid_ = std::make_unique<Peer>();
    solid_->process = required_processes(scenario).front();
    solid_->role = proto::ROLE_SOLID;
    LBMLSM_CHECK(!options_.solid_endpoint.empty(), "coupler: --solid-endpoint is required");
    solid_->channel = std::make_unique<Channel>(Channel::Side::kCoupler, options_.solid_endpoint,
                                                solid_->process, heartbeat);
    if (scenario.has_fluid()) {
      LBMLSM_CHECK(!options_.fluid_endpoint.empty(),
                   "coupler: the scene has a fluid, so --fluid-endpoint is required");
      fluid_ = std::make_unique<Peer>();
      fluid_->process = "fluid_solver";
      fluid_->role = proto::ROLE_FLUID;
      fluid_->channel = std::make_unique<Channel>(Channel::Side::kCoupler, options_.fluid_endpoint,
                                                  "fluid_solver", heartbeat);
    }
    handshake(*solid_);
    if (fluid_) handshake(*fluid_);
    if (!options_.trace.path.empty()) {
      trace_ = std::make_unique<TraceRecorder>(options_.trace, scene_to_text(scenario), scenario.steps(),
                                               fluid_ != nullptr);
    }
    setup_participants();
    if (!options_.quiet) {
      for (const Peer* peer : {solid_.get(), fluid_.get()})
        if (peer) std::fprintf(stderr, "coupler: %s: %s\n", peer->process.c_str(), peer->ready.plan().description().c_str());
    }
    recorder_ = std::make_unique<ObservablesRecorder>(out("observables.h5"), fluid_ != nullptr,
                                                      scene_to_text(scenario));
    recorder_->record(0, 0.0, solid_->ready.solid_observables(),
                      fluid_ ? &fluid_->ready.fluid_observables() : nullptr);
    const int every = scenario.output().observables_every();
    for (std::int64_t step = 1; step <= scenario.steps(); ++step) {
      if (g_stop_signal != 0) {
        throw Error("interrupted by signal " + std::to_string(g_stop_signal) + " after step " +
                    std::to_string(steps_done_));
      }
      advance(step, step % every == 0 || step == scenario.steps());
      steps_done_ = step;
      wall_seconds_ = wall.seconds();
      report_progress(step, false);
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
    std::fprintf(stderr, "coupler: run %s at step %lld: %s\n", status.c_str(),
                 static_cast<long long>(steps_done_ + 1), error.c_str());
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
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "coupler: cannot write the outputs: %s\n", e.what());
    if (exit_code == kExitSuccess) exit_code = kExitError;
  }
  return exit_code;
}

}  // namespace lbmlsm::coupler
