#pragma once
/// @file co_simulation.hpp
/// The coupler: starts nothing, binds one endpoint per participant, runs the handshake and
/// set-up, then enforces the lockstep order of the paper's Fig. 2 every coupling step:
///   SolidStep(forces of step n−1) → SolidState(n) → FluidStep(state n) → FluidForces(n).
/// No participant can run ahead: each request carries the step number it answers.
/// It is the single writer of DIR/observables.h5 and DIR/summary.json.
#include <chrono>
#include <memory>
#include <string>
#include <vector>

#include "lbmlsm/common/channel.hpp"
#include "lbmlsm/common/json_object.hpp"
#include "lbmlsm/common/scene.hpp"
#include "implicit_coupling_statistics.hpp"
#include "lbmlsm/acceleration/interface_acceleration.hpp"
#include "trace_recorder.hpp"

namespace lbmlsm::coupler {

struct CouplerOptions {
  std::string scene_path;
  std::string output_directory;
  std::string solid_endpoint;
  std::string fluid_endpoint;
  std::string curve_key_file;            // --curve-keys: admit only this run's participants
  bool insecure = false;                 // --insecure: plain tcp allowed (warned)
  bool no_shared_arrays = false;         // --no-shared-arrays: raw frames even over ipc
  double connect_timeout_seconds = 60;   // participants must say Hello within this
  double step_timeout_seconds = -1;      // < 0: auto (20 x the slowest reply so far, at least
                                         // 30 s); 0 = wait as long as the peer lives
  double heartbeat_timeout_seconds = 5;  // a silent peer is declared dead after this
  bool quiet = false;                    // no progress line
  std::string restart_file;              // DIR/checkpoint_K.h5 of an earlier run: continue it
  TraceOptions trace;                    // --record: the coupling trace (off when path is empty)
};

/// The solver processes a scene needs, in start order: {"solid_solver"} or
/// {"solid_solver", "fluid_solver"}. A scene without `fluid` starts no fluid process.
std::vector<std::string> required_processes(const proto::Scenario& scenario);

class CoSimulation {
 public:
  CoSimulation(LoadedScene scene, CouplerOptions options);
  ~CoSimulation();

  /// Runs the whole co-simulation; returns the process exit code (lbmlsm::ExitCode).
  int run();

 private:
  struct Peer;
  void handshake(Peer& peer, double timeout_seconds);
  void setup_participants();
  void advance(std::int64_t step, bool want_observables, bool checkpoint);
  /// Implicit coupling (coupling.implicit; docs/protocol.md, "Sub-iterations"; in
  /// co_simulation_implicit.cpp): step `step` iterated until the interface forces converge.
  void advance_implicit(std::int64_t step, bool want_observables, bool checkpoint);
  /// SolidStep(step, iteration) with `forces` → the checked SolidState reply with its arrays.
  /// `forces_checked`: `forces` are values of a reply this coupler has checked for NaN/Inf (the
  /// request then says so, SolidStep.arrays_checked, and the solid need not read them again).
  CouplingMessage exchange_solid(std::int64_t step, int iteration, ArrayFrame forces, bool forces_checked,
                                 bool want_observables, bool checkpoint);
  /// FluidStep(step, iteration) with the solid's arrays (checked by exchange_solid, and so
  /// marked: FluidStep.arrays_checked) → the checked FluidForces reply.
  CouplingMessage exchange_fluid(std::int64_t step, int iteration, ArrayFrame positions, ArrayFrame velocities,
                                 bool want_observables, bool checkpoint);
  /// Checks and records the observables of a step's (last) replies.
  void record_step_observables(std::int64_t step, const proto::SolidState& state,
                               const proto::FluidForces* forces);
  /// The step reply timeout (--step-timeout; auto: 20 x the slowest reply so far).
  std::chrono::milliseconds reply_timeout() const;
  void shutdown_participants(bool success, const std::string& reason);
  /// Records the observables of `step` in observables.h5 (and in the history a checkpoint
  /// keeps).
  void record_observables(std::int64_t step, const proto::SolidObservables& solid,
                          const proto::FluidObservables* fluid);
  /// DIR/checkpoint_K.h5: the coupler's state after step K (the forces for step K+1 and the
  /// observables so far) with external links to the participants' files of the same step.
  void write_checkpoint(std::int64_t step);
  /// Reads options_.restart_file: sets steps_done_, forces_ and the observables history, and
  /// checks that the checkpoint was written for this scene.
  void read_restart();
  /// The checkpoint file name a participant writes for step K.
  std::string participant_checkpoint(std::int64_t step, const std::string& role) const;
  void report_progress(std::int64_t step, bool final_line);
  /// summary.json. with_analysis = false skips the frequency analysis (for the running
  /// summary written every kRunningSummarySeconds during the run).
  JsonObject summary(const std::string& status, const std::string& error, bool with_analysis = true) const;
  static constexpr double kRunningSummarySeconds = 1.0;

  LoadedScene scene_;
  CouplerOptions options_;
  std::unique_ptr<Peer> solid_;
  std::unique_ptr<Peer> fluid_;
  std::unique_ptr<class ObservablesRecorder> recorder_;
  std::unique_ptr<TraceRecorder> trace_;  // null unless --record: the hooks cost one check
  std::int64_t steps_done_ = 0;
  double wall_seconds_ = 0;
  ArrayFrame forces_;  // the last FluidForces frame, forwarded to the next SolidStep
  bool forces_checked_ = true;  // forces_ checked for NaN/Inf (false: read from a checkpoint)
  proto::ObservablesHistory history_;  // kept only when checkpointing
  std::int64_t restart_step_ = 0;
  std::vector<std::string> checkpoints_;  // written so far
  std::string restart_solid_file_, restart_fluid_file_;
  double last_progress_ = 0;
  double last_summary_ = 0;
  double slowest_reply_seconds_ = 0;
  double check_seconds_ = 0;   // NaN checks of the exchanged arrays
  double record_seconds_ = 0;  // trace hooks (record_solid/record_fluid)
  double loop_seconds_ = 0;    // the step loop so far
  double exchange_before_loop_ = 0;  // the channels' exchange seconds of the handshake and set-up
  static constexpr double kMinimumAutoStepTimeout = 30.0;
  /// Implicit coupling: null for the explicit scheme (no coupling.implicit).
  std::unique_ptr<acceleration::InterfaceAcceleration> acceleration_;
  ImplicitCouplingStatistics implicit_statistics_;
};

}  // namespace lbmlsm::coupler
