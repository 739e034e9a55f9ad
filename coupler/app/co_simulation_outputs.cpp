// CoSimulation: what the coupler writes as the single writer of the run's outputs
// (docs/output.md): the rows of DIR/observables.h5, the progress line and DIR/summary.json.
#include <cmath>
#include <cstdio>
#include <map>

#include "breathing_report.hpp"
#include "co_simulation.hpp"
#include "co_simulation_peer.hpp"
#include "observables_recorder.hpp"

namespace lbmlsm::coupler {

namespace {

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long long s = std::llround(seconds);
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%lld:%02lld:%02lld", s / 3600, (s / 60) % 60, s % 60);
  return buffer;
}

}  // namespace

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

void CoSimulation::report_progress(std::int64_t step, bool final_line) {
  if (options_.quiet) return;
  const int period = scene_.scenario().output().progress_every_seconds();
  if (period <= 0 && !final_line) return;
  if (!final_line && wall_seconds_ - last_progress_ < period) return;
  last_progress_ = wall_seconds_;
  const std::int64_t total = scene_.scenario().steps();
  // Rate and ETA from the step loop alone: the set-up before step 1 (building the shell and the
  // lattice, seconds at paper scale) says nothing about the time the remaining steps take.
  const double rate =
      loop_seconds_ > 0 ? static_cast<double>(step - restart_step_) / loop_seconds_ : 0.0;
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

}  // namespace lbmlsm::coupler
