// CoSimulation: the run as a whole (run()): the channels, the handshakes and set-up, the step
// loop of the paper's Fig. 2, the failure handling and the final outputs. The parts live in
//   co_simulation_handshake.cpp   Hello/Welcome, Setup/Ready, Shutdown/Goodbye;
//   co_simulation_step.cpp        one explicit coupling step (Fig. 2) and its two exchanges;
//   co_simulation_implicit.cpp    one implicit step (sub-iterations);
//   co_simulation_checkpoint.cpp  DIR/checkpoint_K.h5 and the restart from it;
//   co_simulation_outputs.cpp     observables.h5 rows, the progress line, summary.json.
#include "co_simulation.hpp"

#include <csignal>
#include <cstdio>
#include <filesystem>

#include "co_simulation_peer.hpp"
#include "lbmlsm/common/participant.hpp"
#include "lbmlsm/common/scene_capabilities.hpp"
#include "lbmlsm/common/stopwatch.hpp"
#include "observables_recorder.hpp"

namespace lbmlsm::coupler {

namespace {

volatile std::sig_atomic_t g_stop_signal = 0;
void on_signal(int signal) { g_stop_signal = signal; }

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
