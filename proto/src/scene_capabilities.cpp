#include "lbmlsm/common/scene_capabilities.hpp"

#include <algorithm>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm {

namespace {
bool nonzero(const proto::Vec3& v) { return v.x() != 0.0 || v.y() != 0.0 || v.z() != 0.0; }
}  // namespace

std::vector<CapabilityUse> required_capabilities(const proto::Scenario& scenario, proto::Role role) {
  std::vector<CapabilityUse> uses;
  const proto::Shell& shell = scenario.shell();
  if (role == proto::ROLE_SOLID) {
    // shell.model needs no capability: it chooses the participant (lbmlsm run starts
    // solid_solver or prescribed_solid), and a participant refuses a model it does not
    // implement at Setup (docs/protocol.md, Set-up).
    if (shell.initial_radial_strain() != 0.0)
      uses.push_back({"initial_radial_strain", "shell.initial_radial_strain",
                      "start the nodes at x_i(0) = C + (1 + eps)(X_i - C)"});
    if (nonzero(shell.initial_velocity()))
      uses.push_back({"initial_velocity", "shell.initial_velocity",
                      "start every node with this velocity"});
    if (shell.substeps() != 0)
      uses.push_back({"substeps", "shell.substeps", "take this many LSM steps per coupling step"});
    if (scenario.has_wall())
      uses.push_back({"wall", "wall", "apply the wall forces of Eqs. (18)-(19) to the LSM nodes"});
    if (scenario.coupling().wall_velocity() == proto::Coupling::STEP_MEAN)
      uses.push_back({"wall_velocity_step_mean", "coupling.wall_velocity",
                      "report (x(t+1) - x(t))/dt, the mean velocity of each interface node over the "
                      "coupling step, instead of v(t+1)"});
    // Only a spring model has spring constants to correct; a prescribed solid has none.
    if (shell.model() == proto::LATTICE_SPRING && shell.surface_correction() != proto::Shell::NONE)
      uses.push_back({"surface_correction", "shell.surface_correction",
                      "scale the spring constants of the surface nodes (docs/scenarios.md)"});
  }
  // Implicit coupling repeats each step: both sides must restore their state at its start.
  if (scenario.coupling().has_implicit())
    uses.push_back({"implicit_coupling", "coupling.implicit",
                    "restore its state at the start of a coupling step and compute the step again "
                    "(sub-iterations, docs/protocol.md)"});
  if (role == proto::ROLE_FLUID && scenario.has_fluid()) {
    const proto::Fluid& fluid = scenario.fluid();
    if (fluid.initial_density_perturbation() != 0.0)
      uses.push_back({"fluid.initial_density_perturbation", "fluid.initial_density_perturbation",
                      "start from rho = rho_0 (1 + delta j0(k r))"});
    const bool own = fluid.has_initial_velocity();
    if (nonzero(own ? fluid.initial_velocity() : shell.initial_velocity()))
      uses.push_back({"initial_velocity", own ? "fluid.initial_velocity" : "shell.initial_velocity",
                      own ? "start the fluid with this uniform velocity"
                          : "start the fluid with the shell's velocity (fluid.initial_velocity "
                            "is not set)"});
  }
  return uses;
}

void check_capabilities(const proto::Scenario& scenario, proto::Role role,
                        const std::string& participant, const std::vector<std::string>& capabilities) {
  for (const CapabilityUse& use : required_capabilities(scenario, role)) {
    const bool listed =
        std::find(capabilities.begin(), capabilities.end(), use.capability) != capabilities.end();
    LBMLSM_CHECK(listed, "the scene sets " << use.field << ", which " << participant
                                           << " does not implement (its Hello does not list the \""
                                           << use.capability << "\" capability; it would have to "
                                           << use.why << "); choose a participant that does, or "
                                           << "remove the field (docs/protocol.md, Capabilities)");
  }
}

}  // namespace lbmlsm
