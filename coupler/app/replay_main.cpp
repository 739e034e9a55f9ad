// replay: drives one real participant with the recorded messages of the other side of a coupling
// trace and compares its replies with the recorded ones. Coupler family: it includes no solver,
// only the protocol. Normally started by `scripts/lbmlsm replay`, which also starts the solver.
#include <hdf5.h>

#include <cstdio>

#include "lbmlsm/common/command_line.hpp"
#include "lbmlsm/common/participant.hpp"
#include "replay.hpp"

int main(int argc, char** argv) {
  using namespace lbmlsm;
  CommandLine cli("replay",
                  "Replays one participant of a run recorded with `lbmlsm run --record TRACE`: binds\n"
                  "ENDPOINT for that role, sends the recorded Setup, then each step the recorded\n"
                  "request (the other side's data, exactly as the coupler forwarded it), and compares\n"
                  "every reply with the recorded one. Prints the first step, node (id) and component\n"
                  "where they differ; exits 0 and prints 'replay: matched N steps ...' only if all\n"
                  "matched. Normally started by `scripts/lbmlsm replay`, which starts the solver.");
  cli.add_option("trace", "FILE", "the coupling trace (HDF5, docs/output.md)");
  cli.add_option("side", "solid|fluid", "which participant to replay");
  cli.add_option("endpoint", "ENDPOINT", "endpoint to bind for the participant (ipc:// or tcp://)", "");
  cli.add_option("tolerance", "X", "relative tolerance (of the array's largest |value|); 0 = bit for bit", "0");
  cli.add_option("out", "DIR", "Setup.output_directory for the participant (default: none, it writes no files)", "");
  cli.add_option("connect-timeout", "SECONDS", "the participant must connect within this", "60");
  cli.add_option("step-timeout", "SECONDS", "fail if a step reply takes longer (0 = no limit)", "0");
  cli.add_option("heartbeat-timeout", "SECONDS", "declare a silent participant dead after this", "5");
  cli.add_option("restart", "CHECKPOINT",
                 "DIR/checkpoint_K.h5 of the recorded run: start the participant from step K (the trace "
                 "must start at step K+1)", "");
  cli.add_flag("plan", "check that the trace can be replayed for SIDE, print what to start as JSON, and exit");
  cli.add_flag("quiet", "only the verdict");
  try {
    if (!cli.parse(argc, argv)) return kExitSuccess;
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // errors are reported as lbmlsm::Error
    coupler::ReplayOptions options;
    options.trace_path = cli.get("trace");
    const std::string side = cli.get("side");
    LBMLSM_CHECK(side == "solid" || side == "fluid", "replay: --side must be solid or fluid, got '" << side << "'");
    options.solid = side == "solid";
    options.endpoint = cli.get("endpoint");
    options.output_directory = cli.get("out");
    options.tolerance = cli.get_double("tolerance");
    LBMLSM_CHECK(options.tolerance >= 0, "replay: --tolerance must be >= 0");
    options.connect_timeout_seconds = cli.get_double("connect-timeout");
    options.step_timeout_seconds = cli.get_double("step-timeout");
    options.heartbeat_timeout_seconds = cli.get_double("heartbeat-timeout");
    options.quiet = cli.flag("quiet");
    options.restart_file = cli.get("restart");
    coupler::Replay replay(options);
    if (cli.flag("plan")) {
      std::printf("%s\n", replay.plan().dump().c_str());
      return kExitSuccess;
    }
    LBMLSM_CHECK(!options.endpoint.empty(), "replay: --endpoint is required");
    return replay.run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "replay: %s\n", e.what());
    return kExitError;
  }
}
