#pragma once
/// @file solid_process.hpp
/// The solid participant: the lattice spring shell of a scene, driven by the coupler over the
/// protocol of docs/protocol.md. This file is the only place where the lattice spring library
/// (lbmlsm::solid) meets the protocol (lbmlsm::coupling).
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "lbmlsm/common/participant.hpp"
#include "lbmlsm/proto/coupling.pb.h"
#include "lbmlsm/solid/lattice_spring_solver.hpp"
#include "lbmlsm/solid/time_step_stability.hpp"

namespace lbmlsm::solid {

/// A scene's shell, built and checked: the solver in its initial state, the interface nodes.
struct SolidModelSetup {
  std::unique_ptr<LatticeSpringSolver> solver;
  Eigen::Vector3d reference_center;
  StabilityReport stability;
  std::vector<std::int64_t> interface_nodes;  ///< node ids exchanged with the fluid, ascending
  double build_seconds = 0;
};

/// Builds the shell of `scenario` (paper Sec. II B and III A), applies the initial strain and
/// velocity, and checks the time step. `fluid_present` selects interface nodes: nodes whose
/// reference distance to the centre is at most b + D + 2Δx (b inner radius, D the coupling
/// cutoff): only they can lie within D of a boundary link as long as the shell's inner surface
/// moves less than 2Δx. Throws lbmlsm::Error for refused physics, naming the field.
SolidModelSetup build_solid_model(const proto::Scenario& scenario, bool fluid_present);

/// The plan line of a built model (for `lbmlsm check`, Ready and summary.json).
proto::SolverPlan solid_plan(const SolidModelSetup& model);

/// Observables in protocol form.
proto::SolidObservables solid_observables(const SolidModelSetup& model);

/// Writes the full dynamical state after `step` (positions, velocities, external forces of
/// every node, the LSM step count) to `path` (docs/output.md, "Checkpoints").
void write_solid_checkpoint(const SolidModelSetup& model, std::int64_t step, const std::string& path);

/// Restores a state written by write_solid_checkpoint() into a model built from the same
/// scene. Throws lbmlsm::Error (naming the file) for another scene, step or file format.
void restore_solid_checkpoint(SolidModelSetup& model, const std::string& path, std::int64_t step);

/// The Hello capabilities of solid_solver (docs/protocol.md, Capabilities): the scene fields it
/// implements, and "checkpoint".
const std::vector<std::string>& solid_capabilities();

/// Runs the participant loop against the coupler at `endpoint`; returns the process exit code.
int run_solid_participant(const CouplerAddress& coupler, double connect_timeout_seconds);

}  // namespace lbmlsm::solid
