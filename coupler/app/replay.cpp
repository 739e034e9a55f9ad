#include "replay.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

#include <filesystem>

#include "lbmlsm/common/channel.hpp"
#include "lbmlsm/common/checkpoint_file.hpp"
#include "lbmlsm/common/participant.hpp"
#include "lbmlsm/common/stopwatch.hpp"
#include "replay_comparison.hpp"
#include "trace_format.hpp"

namespace lbmlsm::coupler {

namespace {

std::chrono::milliseconds seconds_to_ms(double seconds) {
  return std::chrono::milliseconds(static_cast<long long>(1000.0 * seconds));
}

std::vector<double> to_vector(const google::protobuf::RepeatedField<double>& r) {
  return std::vector<double>(r.begin(), r.end());
}

std::string process_of(const std::string& implementation, bool solid) {
  if (implementation.empty()) return solid ? "solid_solver" : "fluid_solver";
  return implementation.substr(0, implementation.find(' '));
}

}  // namespace

Replay::Replay(ReplayOptions options) : options_(std::move(options)), trace_(options_.trace_path) {
  LBMLSM_CHECK(options_.solid || trace_.fluid_present(),
               "trace '" << trace_.path() << "' is of a run without a fluid: there is no fluid side to replay");
  LBMLSM_CHECK(trace_.has_setup(options_.solid),
               "trace '" << trace_.path() << "' holds no Setup/Ready of the " << side()
                         << " (the run failed before its set-up finished)");
  if (!options_.restart_file.empty()) {
    // The coupler's checkpoint file (docs/output.md, "Checkpoints") names the participant's.
    const CheckpointFile checkpoint(options_.restart_file, CheckpointFile::Mode::kRead);
    restart_step_ = checkpoint.int_attribute("step");
    const std::string name = checkpoint.string_attribute(side() + "_file");
    restart_participant_file_ =
        (std::filesystem::absolute(options_.restart_file).parent_path() / name).string();
    LBMLSM_CHECK(std::filesystem::exists(restart_participant_file_),
                 "the checkpoint '" << options_.restart_file << "' refers to '" << restart_participant_file_
                                    << "', which does not exist");
    restart_forces_ = checkpoint.read_doubles("coupler/forces");
  }
  const std::string refusal = trace_.replay_refusal(restart_step_ + 1);
  LBMLSM_CHECK(refusal.empty(), "cannot replay: " << refusal);
}

JsonObject Replay::plan() const {
  const std::string implementation = trace_.string_attribute(side() + "_implementation");
  JsonObject plan;
  plan.set("trace", trace_.path())
      .set("side", side())
      .set("implementation", implementation)
      .set("process", process_of(implementation, options_.solid))
      .set("steps", static_cast<long long>(trace_.rows()))
      .set("interface_nodes", static_cast<long long>(trace_.interface_nodes()))
      .set("omp_num_threads", trace_.int_attribute("omp_num_threads"))
      .set("omp_num_threads_env", trace_.string_attribute("omp_num_threads_env"))
      .set("status", trace_.string_attribute("status"));
  return plan;
}

int Replay::run() {
  const bool solid = options_.solid;
  const std::string recorded_implementation = trace_.string_attribute(side() + "_implementation");
  const std::string process = process_of(recorded_implementation, solid);
  const proto::Role role = solid ? proto::ROLE_SOLID : proto::ROLE_FLUID;
  ReplayComparison comparison(options_.tolerance, trace_.node_ids());
  std::int64_t steps_done = 0;
  std::unique_ptr<Channel> channel;
  Stopwatch wall;
  bool welcomed = false;
  bool hello_received = false;
  auto finish = [&](bool success, const std::string& reason) {
    // Like the coupler: a participant refused at the handshake gets Error (and owes no
    // Goodbye); otherwise Shutdown, then the Goodbye within seconds (best effort).
    if (!channel || !hello_received) return;
    try {
      if (!welcomed) {
        proto::Envelope error;
        error.mutable_error()->set_message(reason);
        channel->send(error);
        return;
      }
      proto::Envelope shutdown;
      shutdown.mutable_shutdown()->set_success(success);
      shutdown.mutable_shutdown()->set_reason(reason);
      channel->send(shutdown);
      for (proto::Envelope bye = channel->receive(seconds_to_ms(5.0)); bye.body_case() != proto::Envelope::kGoodbye;)
        bye = channel->receive(seconds_to_ms(5.0));
    } catch (...) {
    }
  };
  try {
    channel = std::make_unique<Channel>(Channel::Side::kCoupler, options_.endpoint, process,
                                        seconds_to_ms(options_.heartbeat_timeout_seconds));
    // Handshake, as the coupler does it.
    proto::Envelope hello;
    try {
      hello = channel->receive(seconds_to_ms(options_.connect_timeout_seconds));
    } catch (const PeerTimeout&) {
      throw PeerTimeout(process + " did not connect to " + options_.endpoint + " within " +
                        std::to_string(options_.connect_timeout_seconds) + " s (was it started?)");
    }
    hello_received = true;
    LBMLSM_CHECK(hello.body_case() == proto::Envelope::kHello,
                 "protocol error: the first message must be hello, got " << body_name(hello.body_case()));
    LBMLSM_CHECK(hello.hello().protocol_version() == proto::PROTOCOL_VERSION_CURRENT,
                 "the replayed participant speaks protocol version " << hello.hello().protocol_version()
                                                                     << ", the trace version "
                                                                     << proto::PROTOCOL_VERSION_CURRENT);
    LBMLSM_CHECK(hello.hello().role() == role, "the replayed participant announced role "
                                                   << proto::Role_Name(hello.hello().role()) << ", expected "
                                                   << proto::Role_Name(role));
    proto::Envelope welcome;
    welcome.mutable_welcome()->set_protocol_version(proto::PROTOCOL_VERSION_CURRENT);
    welcome.mutable_welcome()->set_run_id("replay-" + std::to_string(::getpid()));
    const auto& capabilities = hello.hello().capabilities();
    const bool raw = std::find(capabilities.begin(), capabilities.end(), "raw_arrays") != capabilities.end();
    welcome.mutable_welcome()->set_raw_arrays(raw);  // as the coupler does
    const bool shared = offer_shared_arrays(hello.hello(), options_.endpoint);
    welcome.mutable_welcome()->set_shared_arrays(shared);
    channel->send(welcome);
    channel->set_raw_arrays(raw);
    channel->set_shared_arrays(shared);
    welcomed = true;
    const std::string implementation = hello.hello().implementation();
    if (!options_.quiet) {
      std::printf("replay: %s side of %s: %lld recorded steps, %lld interface nodes; replaying %s (recorded: %s)\n",
                  side().c_str(), trace_.path().c_str(), static_cast<long long>(trace_.rows()),
                  static_cast<long long>(trace_.interface_nodes()), implementation.c_str(),
                  recorded_implementation.c_str());
      std::fflush(stdout);
    }

    // Set-up: the recorded Setup, except where the participant may write its own files.
    proto::Envelope setup;
    *setup.mutable_setup() = trace_.setup(solid);
    setup.mutable_setup()->set_output_directory(options_.output_directory);
    if (restart_step_ > 0) {
      setup.mutable_setup()->set_restart_file(restart_participant_file_);
      setup.mutable_setup()->set_restart_step(restart_step_);
    }
    channel->send(setup);
    const proto::Ready ready =
        channel->expect(proto::Envelope::kReady, seconds_to_ms(options_.connect_timeout_seconds * kSetupTimeoutFactor)).envelope.ready();
    const proto::Ready recorded_ready = trace_.ready(solid);
    // A trace recorded from step A of an uninterrupted run holds the Ready of step 0; the
    // restored participant reports the state of step A − 1, so only the interface is compared.
    const bool restarted_from_elsewhere =
        restart_step_ > 0 && trace_.setup(solid).restart_step() != restart_step_;
    bool ok = true;
    if (solid) {
      const auto& a = recorded_ready.interface();
      const auto& b = ready.interface();
      ok = comparison.compare_ids("Ready.interface.node_ids",
                                  std::vector<std::int64_t>(a.node_ids().begin(), a.node_ids().end()),
                                  std::vector<std::int64_t>(b.node_ids().begin(), b.node_ids().end())) &&
           comparison.compare_array(0, "Ready.interface.reference_positions", to_vector(a.reference_positions()),
                                    b.reference_positions().data(), b.reference_positions_size()) &&
           comparison.compare_array(0, "Ready.interface.initial_positions", to_vector(a.initial_positions()),
                                    b.initial_positions().data(), b.initial_positions_size()) &&
           comparison.compare_array(0, "Ready.interface.initial_velocities", to_vector(a.initial_velocities()),
                                    b.initial_velocities().data(), b.initial_velocities_size()) &&
           comparison.compare_scalars(0, "Ready.interface", {"node_mass"}, {a.node_mass()}, {b.node_mass()}) &&
           (restarted_from_elsewhere ||
            comparison.compare_scalars(0, "Ready.solid_observables",
                                      trace::observable_columns(*proto::SolidObservables::descriptor()),
                                      trace::flatten_observables(recorded_ready.solid_observables()),
                                      trace::flatten_observables(ready.solid_observables())));
    } else {
      ok = restarted_from_elsewhere ||
           comparison.compare_scalars(0, "Ready.fluid_observables",
                                      trace::observable_columns(*proto::FluidObservables::descriptor()),
                                      trace::flatten_observables(recorded_ready.fluid_observables()),
                                      trace::flatten_observables(ready.fluid_observables()));
    }

    // The steps: the other side's recorded messages in, this side's replies compared.
    const auto reply_timeout = seconds_to_ms(options_.step_timeout_seconds);
    const char* observables_table = solid ? trace::kSolidObservables : trace::kFluidObservables;
    const std::vector<std::string> columns = trace_.observable_columns(observables_table);
    const std::size_t n3 = 3 * static_cast<std::size_t>(trace_.interface_nodes());
    std::vector<double> a, b, recorded;
    double last_report = 0;
    for (std::int64_t row = 0; ok && row < trace_.rows(); ++row) {
      const std::int64_t step = trace_.steps()[static_cast<std::size_t>(row)];
      const bool want = trace_.want_observables()[static_cast<std::size_t>(row)] != 0;
      CouplingMessage request;
      if (solid) {
        proto::SolidStep* s = request.envelope.mutable_solid_step();
        s->set_step(step);
        s->set_want_observables(want);
        if (trace_.fluid_present()) {
          // SolidStep(n).fluid_forces = FluidForces(n−1).forces; zero before the first fluid step.
          if (row == 0 && restart_step_ > 0) a = restart_forces_;
          else if (row == 0) a.assign(n3, 0.0);
          else trace_.read_array(trace::kForces, row - 1, a);
        } else {
          a.clear();
        }
        request.arrays.emplace_back(a.data(), a.size());
      } else {
        proto::FluidStep* f = request.envelope.mutable_fluid_step();
        f->set_step(step);
        f->set_want_observables(want);
        trace_.read_array(trace::kPositions, row, a);
        trace_.read_array(trace::kVelocities, row, b);
        request.arrays.emplace_back(a.data(), a.size());
        request.arrays.emplace_back(b.data(), b.size());
      }
      channel->send(std::move(request));
      const CouplingMessage reply =
          channel->expect(solid ? proto::Envelope::kSolidState : proto::Envelope::kFluidForces, reply_timeout);
      if (solid) {
        const proto::SolidState& state = reply.envelope.solid_state();
        LBMLSM_CHECK(state.step() == step, "protocol error: the replayed solid answered step "
                                               << state.step() << " to a request for step " << step);
        if (n3 > 0) {
          trace_.read_array(trace::kPositions, row, recorded);
          ok = comparison.compare_array(step, "SolidState.positions", recorded, reply.arrays[0].data(),
                                        static_cast<int>(reply.arrays[0].size()));
          if (ok) {
            trace_.read_array(trace::kVelocities, row, recorded);
            ok = comparison.compare_array(step, "SolidState.velocities", recorded, reply.arrays[1].data(),
                                          static_cast<int>(reply.arrays[1].size()));
          }
        }
        if (ok && want)
          ok = comparison.compare_scalars(step, "SolidState.observables", columns,
                                          trace_.read_observables(observables_table, row),
                                          trace::flatten_observables(state.observables()));
      } else {
        const proto::FluidForces& forces = reply.envelope.fluid_forces();
        LBMLSM_CHECK(forces.step() == step, "protocol error: the replayed fluid answered step "
                                                << forces.step() << " to a request for step " << step);
        trace_.read_array(trace::kForces, row, recorded);
        ok = comparison.compare_array(step, "FluidForces.forces", recorded, reply.arrays[0].data(),
                                      static_cast<int>(reply.arrays[0].size()));
        if (ok && want)
          ok = comparison.compare_scalars(step, "FluidForces.observables", columns,
                                          trace_.read_observables(observables_table, row),
                                          trace::flatten_observables(forces.observables()));
      }
      if (ok) steps_done = step - restart_step_;  // steps replayed (the trace may start after a checkpoint)
      if (!options_.quiet && wall.seconds() - last_report >= 10) {
        last_report = wall.seconds();
        std::printf("replay: step %lld (%lld of %lld) matched\n", static_cast<long long>(step),
                    static_cast<long long>(step - restart_step_), static_cast<long long>(trace_.rows()));
        std::fflush(stdout);
      }
    }
    if (!ok) {
      finish(false, "replay found a difference");
      std::printf("%s\n", comparison.mismatch().c_str());
      std::printf("replay: FAILED: %lld steps matched, then the replayed %s differs from the recording\n",
                  static_cast<long long>(steps_done), side().c_str());
      return kExitError;
    }
    finish(true, "replay completed");
    if (options_.tolerance == 0) {
      std::printf("replay: matched %lld steps bit for bit (max |diff| = 0)\n", static_cast<long long>(steps_done));
    } else {
      std::printf("replay: matched %lld steps to relative tolerance %g (max |diff| = %.3g, max relative diff = %.3g)\n",
                  static_cast<long long>(steps_done), options_.tolerance, comparison.max_abs_difference(),
                  comparison.max_relative_difference());
    }
    return kExitSuccess;
  } catch (const PeerGone& e) {
    std::printf("replay: FAILED: the replayed %s went away after step %lld: %s\n", process.c_str(),
                static_cast<long long>(steps_done + restart_step_), e.what());
    return kExitPeerGone;
  } catch (const std::exception& e) {
    finish(false, e.what());
    std::printf("replay: FAILED after step %lld: %s\n", static_cast<long long>(steps_done + restart_step_), e.what());
    return kExitError;
  }
}

}  // namespace lbmlsm::coupler
