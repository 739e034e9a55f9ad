// solid_solver: the lattice spring (LSM) participant of an lbmlsm co-simulation.
#include <omp.h>

#include <cstdio>

#include "lbmlsm/common/command_line.hpp"
#include "lbmlsm/common/json_object.hpp"
#include "lbmlsm/common/participant.hpp"
#include "lbmlsm/common/scene.hpp"
#include "solid_process.hpp"

int main(int argc, char** argv) {
  using namespace lbmlsm;
  CommandLine cli("solid_solver",
                  "The lattice spring shell of an lbmlsm co-simulation (paper Sec. II B): connects to\n"
                  "the coupler and advances the shell one coupling step per request. Normally started\n"
                  "by `scripts/lbmlsm run`. With --check, builds the shell of a scene, checks its time\n"
                  "step and prints the plan as JSON without connecting to anything.");
  add_participant_options(cli, "solid");
  cli.add_flag("fluid", "with --check: plan as if a fluid were present (interface nodes)");
  cli.add_option("threads", "N", "OpenMP threads (default: OMP_NUM_THREADS or all cores)", "");
  try {
    if (!cli.parse(argc, argv)) return kExitSuccess;
    if (!cli.get("threads").empty()) omp_set_num_threads(static_cast<int>(cli.get_int("threads")));
    if (cli.has("check")) {
      LoadedScene scene = load_scene(cli.get("check"), cli.get_all("set"));
      validate_scene(scene);
      const bool fluid = cli.flag("fluid") || scene.scenario().has_fluid();
      solid::SolidModelSetup model;
      try {
        model = solid::build_solid_model(scene.scenario(), fluid);
      } catch (const SceneFieldError& e) {
        throw scene.located(e);
      }
      const proto::SolverPlan plan = solid::solid_plan(model);
      JsonObject json;
      json.set("process", "solid_solver")
          .set("node_count", static_cast<long long>(plan.node_count()))
          .set("bond_count", static_cast<long long>(plan.bond_count()))
          .set("interface_nodes", static_cast<long long>(model.interface_nodes.size()))
          .set("substeps", plan.substeps())
          .set("time_step", plan.time_step())
          .set("max_angular_frequency", plan.max_angular_frequency())
          .set("max_angular_frequency_bound", model.stability.omega_max_bound)
          .set("max_angular_frequency_estimate", model.stability.omega_max_estimate)
          .set("lanczos_iterations", model.stability.lanczos_iterations)
          .set("stability_limit_time_step", plan.stability_limit_time_step())
          .set("memory_bytes", static_cast<long long>(plan.memory_bytes()))
          .set("build_seconds", model.build_seconds)
          .set("capabilities", solid::solid_capabilities())
          .set("description", plan.description());
      std::printf("%s\n", json.dump().c_str());
      return kExitSuccess;
    }
    require_usage(cli.has("coupler"), "solid_solver: --coupler ENDPOINT or --check SCENE is required "
                                      "(see solid_solver --help)");
    return solid::run_solid_participant(coupler_address_from(cli), cli.get_double("connect-timeout"));
  } catch (const UsageError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "solid_solver: %s\n", e.what());
    return kExitError;
  }
}
