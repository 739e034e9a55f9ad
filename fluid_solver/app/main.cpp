// fluid_solver: the D3Q19 lattice Boltzmann participant of an lbmlsm co-simulation.
#include <omp.h>

#include <cstdio>

#include "fluid_process.hpp"
#include "lbmlsm/common/command_line.hpp"
#include "lbmlsm/common/json_object.hpp"
#include "lbmlsm/common/participant.hpp"
#include "lbmlsm/common/scene.hpp"

int main(int argc, char** argv) {
  using namespace lbmlsm;
  CommandLine cli("fluid_solver",
                  "The enclosed fluid of an lbmlsm co-simulation (paper Sec. II A): D3Q19 lattice\n"
                  "Boltzmann with Ladd's collision, coupled to the shell by moving link bounce-back\n"
                  "(Sec. II C). Normally started by `scripts/lbmlsm run`. With --check, validates the\n"
                  "scene's fluid (viscosity range, box) and prints the plan as JSON.");
  add_participant_options(cli, "fluid");
  cli.add_option("threads", "N", "OpenMP threads (default: OMP_NUM_THREADS or all cores)", "");
  cli.add_option("verlet-skin", "S",
                 "Verlet skin of the Eq. (13)/(16) candidate lists, lattice units; work only: the "
                 "results are the same bits for any skin (docs/performance.md)",
                 std::to_string(fluid::kDefaultVerletSkin).substr(0, 3));
  try {
    if (!cli.parse(argc, argv)) return kExitSuccess;
    if (!cli.get("threads").empty()) omp_set_num_threads(static_cast<int>(cli.get_int("threads")));
    if (cli.has("check")) {
      LoadedScene scene = load_scene(cli.get("check"), cli.get_all("set"));
      validate_scene(scene);
      LBMLSM_CHECK(scene.scenario().has_fluid(), "the scene has no 'fluid { ... }' block");
      proto::SolverPlan plan;
      fluid::RelaxationParameters relaxation;
      try {
        plan = fluid::fluid_plan(scene.scenario());
        relaxation = fluid::scene_relaxation(scene.scenario());
      } catch (const SceneFieldError& e) {
        throw scene.located(e);
      }
      JsonObject json;
      json.set("process", "fluid_solver")
          .set("node_count", static_cast<long long>(plan.node_count()))
          .set("fluid_nodes_estimate", static_cast<long long>(plan.active_node_count()))
          .set("lambda", relaxation.lambda)
          .set("lambda_bulk", relaxation.lambda_bulk)
          .set("memory_bytes", static_cast<long long>(plan.memory_bytes()))
          .set("build_seconds", 0.0)
          .set("capabilities", fluid::fluid_capabilities())
          .set("description", plan.description());
      std::printf("%s\n", json.dump().c_str());
      return kExitSuccess;
    }
    require_usage(cli.has("coupler"), "fluid_solver: --coupler ENDPOINT or --check SCENE is required");
    const double skin = cli.get_double("verlet-skin");
    if (!(skin > 0.0 && skin <= 10.0)) {
      std::fprintf(stderr, "fluid_solver: --verlet-skin %s: must be a number in (0, 10]\n",
                   cli.get("verlet-skin").c_str());
      return kExitUsage;
    }
    return fluid::run_fluid_participant(coupler_address_from(cli), cli.get_double("connect-timeout"),
                                        skin);
  } catch (const UsageError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fluid_solver: %s\n", e.what());
    return kExitError;
  }
}
