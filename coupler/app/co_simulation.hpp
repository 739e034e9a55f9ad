#pragma once
/// @file co_simulation.hpp
/// The coupler: starts nothing, binds one endpoint per participant, runs the handshake and
/// set-up, then enforces the lockstep order of the paper's Fig. 2 every coupling step:
///   SolidStep(forces of step n−1) → SolidState(n) → FluidStep(state n) → FluidForces(n).
/// No participant can run ahead: each request carries the step number it answers.
/// It is the single writer of DIR/observables.h5 and DIR/summary.json.
#include <memory>
#include <string>
#include <vector>

#include "lbmlsm/common/channel.hpp"
#include "lbmlsm/common/json_object.hpp"
#include "lbmlsm/common/scene.hpp"
#include "trace_recorder.hpp"

namespace lbmlsm::coupler {

struct CouplerOptions {
  std::string scene_path;
  std::string output_directory;
  std::string solid_endpoint;
  std::string fluid_endpoint;
  double connect_timeout_seconds = 60;   // participants must say Hello within this
  double step_timeout_seconds = 0;       // 0 = wait for a step reply as long as the peer lives
  double heartbeat_timeout_seconds = 5;  // a silent peer is declared dead after this
  bool quiet = false;                    // no progress line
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
  void handshake(Peer& peer);
  void setup_participants();
  void advance(std::int64_t step, bool want_observables);
  void shutdown_participants(bool success, const std::string& reason);
  void report_progress(std::int64_t step, bool final_line);
  JsonObject summary(const std::string& status, const std::string& error) const;

  LoadedScene scene_;
  CouplerOptions options_;
  std::unique_ptr<Peer> solid_;
  std::unique_ptr<Peer> fluid_;
  std::unique_ptr<class ObservablesRecorder> recorder_;
  std::unique_ptr<TraceRecorder> trace_;  // null unless --record: the hooks cost one check
  std::int64_t steps_done_ = 0;
  double wall_seconds_ = 0;
  std::vector<double> forces_;  // last FluidForces, fed to the next SolidStep
  double last_progress_ = 0;
};

}  // namespace lbmlsm::coupler
