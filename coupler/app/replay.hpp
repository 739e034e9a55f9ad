#pragma once
/// @file replay.hpp
/// Replays one participant of a recorded run (`scripts/lbmlsm replay trace.h5 --side fluid`):
/// binds the endpoint of that role like the coupler, answers its Hello, sends it the recorded
/// Setup, then drives it step by step with the recorded messages of the other side — exactly the
/// requests the coupler sent — and compares each reply with the recorded reply
/// (ReplayComparison). It stops at the first difference.
///
/// It speaks only the protocol (lbmlsm::Channel, coupling.proto), so any participant binary can
/// be replayed, and it includes no solver.
#include <string>

#include "lbmlsm/common/json_object.hpp"
#include "trace_reader.hpp"

namespace lbmlsm::coupler {

struct ReplayOptions {
  std::string trace_path;
  bool solid = true;                     // --side solid | fluid
  std::string endpoint;                  // to bind for the replayed participant
  std::string output_directory;          // Setup.output_directory sent to it ("" = write nothing)
  double tolerance = 0;                  // 0 = bit for bit (ReplayComparison)
  double connect_timeout_seconds = 60;
  double heartbeat_timeout_seconds = 5;
  double step_timeout_seconds = 0;
  bool quiet = false;
  std::string restart_file;              // DIR/checkpoint_K.h5: start the participant at step K
};

class Replay {
 public:
  /// Opens the trace. Throws lbmlsm::Error if it cannot be replayed for this side (no such
  /// participant recorded, a trace that does not start at step 1, gaps).
  explicit Replay(ReplayOptions options);

  /// What the launcher needs to start the participant: the recorded implementation, its thread
  /// count, the number of steps.
  JsonObject plan() const;

  /// Drives the participant; prints the verdict (last line "replay: matched N steps ..." on
  /// success). Returns 0 when every reply matched, 1 on a difference or error, 3 when the
  /// participant went away.
  int run();

 private:
  std::string side() const { return options_.solid ? "solid" : "fluid"; }

  ReplayOptions options_;
  TraceReader trace_;
  // With --restart: the checkpoint's step K, the participant's own file, and the forces the
  // solid receives at step K+1 (the fluid's of step K).
  std::int64_t restart_step_ = 0;
  std::string restart_participant_file_;
  std::vector<double> restart_forces_;
};

}  // namespace lbmlsm::coupler
