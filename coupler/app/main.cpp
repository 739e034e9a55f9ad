// coupler: the control process of an lbmlsm co-simulation. It includes neither solver: it speaks
// only the protocol of proto/coupling.proto (docs/protocol.md).
#include <malloc.h>

#include <cstdio>

#include "co_simulation.hpp"
#include "trace_recorder.hpp"
#include "lbmlsm/common/command_line.hpp"
#include "lbmlsm/common/json_object.hpp"
#include "lbmlsm/common/participant.hpp"
#include "lbmlsm/common/scene.hpp"
#include "lbmlsm/common/scene_capabilities.hpp"

namespace {
/// {"solid": [{"capability", "field", "why"}...], "fluid": [...]}: what each side must list in
/// its capabilities for this scene (the launcher compares a participant's --check plan with it).
lbmlsm::JsonObject required_capabilities_json(const lbmlsm::proto::Scenario& scenario) {
  lbmlsm::JsonObject sides;
  for (auto role : {lbmlsm::proto::ROLE_SOLID, lbmlsm::proto::ROLE_FLUID}) {
    std::vector<lbmlsm::JsonObject> uses;
    for (const auto& use : lbmlsm::required_capabilities(scenario, role)) {
      lbmlsm::JsonObject u;
      u.set("capability", use.capability).set("field", use.field).set("why", use.why);
      uses.push_back(u);
    }
    sides.set(role == lbmlsm::proto::ROLE_SOLID ? "solid" : "fluid", uses);
  }
  return sides;
}
}  // namespace

int main(int argc, char** argv) {
  // Every step the coupler parses and builds messages of several MB (the interface arrays at
  // paper scale). Keep such buffers on the heap for reuse instead of letting glibc map and unmap
  // them per step: the fresh pages' faults and clearing cost ~10 ms per paper-scale step
  // (measured with perf; docs/performance.md).
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's maximum (64-bit)
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  using namespace lbmlsm;
  CommandLine cli("coupler",
                  "Coordinates an lbmlsm co-simulation: binds one endpoint per solver process,\n"
                  "checks their protocol version, sends them the scene, and enforces the paper's\n"
                  "lockstep order every step (solid update -> fluid update -> forces back).\n"
                  "Writes OUT/observables.h5 and OUT/summary.json. Normally started by\n"
                  "`scripts/lbmlsm run`, which also starts the solvers.");
  cli.add_option("scene", "FILE", "scene in protobuf text format (proto/scenario.proto)");
  cli.add_option("set", "FRAGMENT", "textproto fragment merged over the scene", std::nullopt, true);
  cli.add_option("out", "DIR", "output directory", "");
  cli.add_option("solid-endpoint", "ENDPOINT", "endpoint to bind for the solid (ipc:// or tcp://)", "");
  cli.add_option("fluid-endpoint", "ENDPOINT", "endpoint to bind for the fluid", "");
  cli.add_option("connect-timeout", "SECONDS", "participants must connect within this", "60");
  cli.add_option("curve-keys", "FILE",
                 "CURVE keys of a tcp run (server key pair, the participants' public keys; mode 0600): "
                 "only those participants get in, encrypted (docs/protocol.md, Security)", "");
  cli.add_flag("insecure", "allow tcp endpoints without --curve-keys (anyone reaching the port can join)");
  cli.add_flag("no-shared-arrays",
               "pass the step arrays as raw frames even over ipc, not through shared memory (docs/protocol.md)");
  cli.add_option("step-timeout", "SECONDS|auto",
                 "fail if a step reply takes longer: auto = 20 x the slowest reply so far, at least 30 s; "
                 "0 = no limit", "auto");
  cli.add_option("heartbeat-timeout", "SECONDS", "declare a silent peer dead after this", "5");
  cli.add_option("restart", "FILE", "continue the run of DIR/checkpoint_K.h5 (same scene; steps and output may change)", "");
  cli.add_flag("plan", "validate the scene, print the processes it needs as JSON, and exit");
  cli.add_flag("quiet", "no progress line");
  coupler::add_trace_options(cli);
  try {
    if (!cli.parse(argc, argv)) return kExitSuccess;
    LoadedScene scene = load_scene(cli.get("scene"), cli.get_all("set"));
    validate_scene(scene);
    if (cli.flag("plan")) {
      JsonObject plan;
      plan.set("scene", scene.scenario().name())
          .set("processes", coupler::required_processes(scene.scenario()))
          .set("steps", static_cast<long long>(scene.scenario().steps()))
          .set_bool("fluid", scene.scenario().has_fluid())
          .set_bool("wall", scene.scenario().has_wall())
          .set("capabilities_required", required_capabilities_json(scene.scenario()))
          .set("scene_text", scene_to_text(scene.scenario()));
      std::printf("%s\n", plan.dump().c_str());
      return kExitSuccess;
    }
    coupler::CouplerOptions options;
    options.scene_path = cli.get("scene");
    options.output_directory = cli.get("out");
    require_usage(!options.output_directory.empty(), "coupler: --out DIR is required");
    options.solid_endpoint = cli.get("solid-endpoint");
    options.fluid_endpoint = cli.get("fluid-endpoint");
    options.connect_timeout_seconds = cli.get_double("connect-timeout");
    options.curve_key_file = cli.get("curve-keys");
    options.insecure = cli.flag("insecure");
    options.no_shared_arrays = cli.flag("no-shared-arrays");
    options.step_timeout_seconds =
        cli.get("step-timeout") == "auto" ? -1.0 : cli.get_double("step-timeout");
    require_usage(cli.get("step-timeout") == "auto" || options.step_timeout_seconds >= 0,
                 "coupler: --step-timeout must be auto, 0 or a positive number of seconds");
    options.heartbeat_timeout_seconds = cli.get_double("heartbeat-timeout");
    options.quiet = cli.flag("quiet");
    options.restart_file = cli.get("restart");
    options.trace = coupler::trace_options_from(cli);
    coupler::CoSimulation co_simulation(std::move(scene), options);
    return co_simulation.run();
  } catch (const SceneFieldError& e) {
    std::fprintf(stderr, "coupler: %s\n", e.what());
    return kExitError;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "coupler: %s\n", e.what());
    return kExitError;
  }
}
