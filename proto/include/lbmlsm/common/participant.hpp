#pragma once
/// @file participant.hpp
/// The participant side of the protocol (docs/protocol.md), shared by solid_solver and
/// fluid_solver: handshake, set-up, the request loop, error reporting and shutdown.
/// A solver implements only what a step computes.
#include <chrono>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "lbmlsm/common/channel.hpp"
#include "lbmlsm/common/command_line.hpp"
#include "lbmlsm/common/curve_auth.hpp"
#include "lbmlsm/common/stopwatch.hpp"
#include "lbmlsm/common/wire_checks.hpp"

namespace lbmlsm {

/// Where a participant finds the coupler: `--coupler ENDPOINT [--curve-keys FILE]`.
struct CouplerAddress {
  std::string endpoint;
  std::string curve_key_file;  // a tcp run's CURVE keys (docs/protocol.md, Security); empty: none

  /// The key file's settings (plain when no file is given).
  CurveSecurity curve() const;
};

class Participant {
 public:
  /// Connects to the coupler at `endpoint` as `role`. Hello lists `capabilities` and
  /// "raw_arrays" (every C++ participant exchanges raw array frames when the coupler agrees).
  Participant(proto::Role role, const std::string& endpoint, std::string implementation,
              std::vector<std::string> capabilities);

  /// Connects to `coupler`: with CURVE when it names a key file (docs/protocol.md, Security).
  Participant(proto::Role role, const CouplerAddress& coupler, std::string implementation,
              std::vector<std::string> capabilities);

  /// Hello -> Welcome. A refusal (e.g. protocol version mismatch) throws lbmlsm::Error.
  void handshake(std::chrono::milliseconds timeout);

  /// Waits for Setup. A Shutdown instead (the other participant failed its handshake) is
  /// answered with Goodbye and gives std::nullopt.
  std::optional<proto::Setup> receive_setup(std::chrono::milliseconds timeout);

  /// Sends Ready (after a successful set-up).
  void send_ready(const proto::Ready& ready);

  /// Waits for the next request (a step message or Shutdown). The time spent waiting is
  /// accounted as this step's wait time.
  CouplingMessage next_request();

  /// Waits for the request of step `steps_done + 1` of kind `body` (solid_step or fluid_step).
  /// On Shutdown it answers Goodbye and returns std::nullopt; any other message, a request
  /// for another step, or a non-finite value in the request's arrays is a protocol error
  /// (throws lbmlsm::Error naming both steps, or the field, index and node). The request's
  /// arrays are in `arrays`, in the order of coupling_message.hpp.
  std::optional<CouplingMessage> next_step(proto::Envelope::BodyCase body, std::int64_t steps_done);

  /// As above, with the sub-iterations of implicit coupling (check_step_request's rules for
  /// `position`): the request is either step steps_done + 1 (iteration 0) or the next
  /// iteration of step steps_done.
  std::optional<CouplingMessage> next_step(proto::Envelope::BodyCase body, const StepPosition& position);

  /// Sends a step reply (its arrays in `reply.arrays`, moved out). `timing` (inside the
  /// reply's envelope) gets this step's wait and exchange seconds filled in, and the totals are
  /// accumulated.
  void send_reply(CouplingMessage& reply, proto::StepTiming* timing, double compute_seconds);

  /// Reports a fatal error to the coupler (best effort; never throws).
  void send_error(const std::string& message, std::int64_t step) noexcept;

  /// Answers Shutdown with Goodbye carrying the totals.
  void send_goodbye(std::int64_t steps) noexcept;

  const proto::StepTiming& totals() const { return totals_; }
  Channel& channel() { return channel_; }

 private:
  /// check_step_request, its time added to this step's exchange.
  bool checked_step_request(const CouplingMessage& message, proto::Envelope::BodyCase body,
                            const StepPosition& position);

  proto::Role role_;
  std::string implementation_;
  std::vector<std::string> capabilities_;
  Channel channel_;
  proto::StepTiming totals_;
  double last_wait_ = 0;
  double last_exchange_ = 0;
  double unreported_send_seconds_ = 0;  // the last reply's send time, in the next step's timing
};

/// The command-line contract every participant executable honours, because the launcher relies
/// on it: `--coupler ENDPOINT` (run), `--curve-keys FILE` (a tcp run's keys), `--check SCENE
/// [--set FRAGMENT]...` (validate `what` and print the plan as JSON), `--connect-timeout SECONDS`.
void add_participant_options(CommandLine& cli, const std::string& what);

/// `--coupler` and `--curve-keys` of a command line made by add_participant_options.
CouplerAddress coupler_address_from(const CommandLine& cli);

/// The whole life of a participant process: connect as `role`, handshake, receive Setup, then
/// `body(link, setup, steps_done)`, which builds the model (answering Ready or Error) and runs
/// the step loop, returning the exit code. Failures are mapped alike for every participant:
/// a vanished coupler gives kExitPeerGone and "NAME: the coupler went away at step N", any other
/// error is reported to the coupler (best effort) and gives kExitError.
int run_participant(const std::string& name, proto::Role role, const CouplerAddress& coupler,
                    const std::vector<std::string>& capabilities, double connect_timeout_seconds,
                    const std::function<int(Participant& link, const proto::Setup& setup,
                                            std::int64_t& steps_done)>& body);

/// Throws lbmlsm::Error naming `field`, the index, interface node and component of the first
/// NaN/Inf in a node-major 3n array received at `step` (first_non_finite_index, one pass).
void check_finite_input(const char* field, const ArrayFrame& values, std::int64_t step);

/// Copies the interface nodes `ids` of a structure-of-arrays field into a node-major float64
/// frame [x0,y0,z0,...] (3 ids.size() values).
template <class Field, class Ids>
ArrayFrame gather_xyz(const Field& x, const Field& y, const Field& z, const Ids& ids) {
  return gather_xyz(x, y, z, ids, ArrayFrame(3 * ids.size()));
}

/// gather_xyz into `out` (3 ids.size() values), e.g. a frame of Channel::new_array, which with
/// shared arrays lies in the segment the reply is sent from (no copy at sending).
template <class Field, class Ids>
ArrayFrame gather_xyz(const Field& x, const Field& y, const Field& z, const Ids& ids, ArrayFrame out) {
  LBMLSM_ASSERT(out.size() == 3 * ids.size());
  double* d = out.data();
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const auto i = static_cast<std::size_t>(ids[k]);
    d[3 * k] = x[i], d[3 * k + 1] = y[i], d[3 * k + 2] = z[i];
  }
  return out;
}

/// Copies a structure-of-arrays field into a packed node-major float64 array [x0,y0,z0,...].
template <class Field>
void pack_xyz(const Field& x, const Field& y, const Field& z,
              google::protobuf::RepeatedField<double>* out) {
  const std::size_t n = x.size();
  out->Resize(static_cast<int>(3 * n), 0.0);
  double* d = out->mutable_data();
  for (std::size_t i = 0; i < n; ++i) {
    d[3 * i] = x[i];
    d[3 * i + 1] = y[i];
    d[3 * i + 2] = z[i];
  }
}

/// Exit codes shared by the lbmlsm executables.
enum ExitCode : int {
  kExitSuccess = 0,
  kExitError = 1,        // the run failed (bad input, refused physics, solver error)
  kExitUsage = 2,        // bad command line
  kExitPeerGone = 3,     // the other side went away
  kExitInterrupted = 130 // SIGINT/SIGTERM
};

}  // namespace lbmlsm
