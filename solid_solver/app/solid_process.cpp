#include "solid_process.hpp"

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <sstream>

#include "lbmlsm/common/checkpoint_file.hpp"
#include "lbmlsm/common/field_series_file.hpp"
#include "lbmlsm/common/participant.hpp"
#include "lbmlsm/common/scene.hpp"
#include "lbmlsm/common/stopwatch.hpp"
#include "lbmlsm/common/vec3.hpp"
#include "lbmlsm/solid/equivalent_strain.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "lbmlsm/solid/solid_guards.hpp"
#include "lbmlsm/solid/spring_network.hpp"
#include "lbmlsm/solid/surface_correction.hpp"
#include "solid_step_snapshot.hpp"

namespace lbmlsm::solid {

SolidModelSetup build_solid_model(const proto::Scenario& scenario, bool fluid_present) {
  Stopwatch clock;
  const proto::Shell& shell = scenario.shell();
  LBMLSM_CHECK(shell.model() == proto::LATTICE_SPRING,
               "shell.model = " << proto::SolidModel_Name(shell.model())
                                << " is not implemented by solid_solver (only LATTICE_SPRING)");
  SolidModelSetup model;
  model.reference_center = to_eigen(shell.center());
  const auto sites = spherical_shell_sites(shell.middle_radius(), shell.thickness());
  LBMLSM_CHECK(!sites.empty(), "shell with R = " << shell.middle_radius() << ", h = "
                                                 << shell.thickness() << " contains no lattice node");
  SpringNetwork network(sites, model.reference_center, shell.young_modulus(), shell.density());
  switch (shell.surface_correction()) {
    case proto::Shell::NONE:
      break;
    case proto::Shell::MEMBRANE:  // surface_correction.hpp: the derivation
      network.set_stiffness_scales(membrane_stiffness_scales(network, model.reference_center));
      break;
    default:
      throw SceneFieldError({"shell", "surface_correction"},
                            "shell.surface_correction = " +
                                std::to_string(static_cast<int>(shell.surface_correction())) +
                                " is not implemented by solid_solver (NONE, MEMBRANE)");
  }
  try {
    model.stability = check_stability(network, shell.substeps(), 1.0);
  } catch (const Error& e) {
    throw SceneFieldError({"shell", "substeps"},
                          "shell.substeps = " + std::to_string(shell.substeps()) + ": " + e.what());
  }
  model.solver =
      std::make_unique<LatticeSpringSolver>(std::move(network), model.stability.substeps, 1.0);
  if (shell.initial_radial_strain() != 0.0)
    model.solver->apply_radial_strain(model.reference_center, shell.initial_radial_strain());
  model.solver->set_uniform_velocity(to_eigen(shell.initial_velocity()));
  if (scenario.has_wall()) {
    // Paper Eqs. (18)–(19): evaluated at every LSM step; substeps: 0 lets the solver add
    // substeps while nodes are near the wall (LatticeSpringSolver::set_wall).
    const proto::Wall& w = scenario.wall();
    try {
      model.solver->set_wall(
          WallForce(w.kind() == proto::Wall::ADHESIVE ? WallForce::Kind::kAdhesive
                                                      : WallForce::Kind::kHard,
                    w.position(), w.sigma(), w.epsilon(), w.cutoff()),
          model.stability.omega_max, shell.substeps() == 0);
    } catch (const SceneFieldError&) {
      throw;
    } catch (const Error& e) {
      throw SceneFieldError({"wall"}, e.what());
    }
  }

  if (fluid_present) {
    const double b = shell.middle_radius() - 0.5 * shell.thickness();
    const double reach = b + scenario.coupling().cutoff() + 2.0;
    const NodeArrays& X = model.solver->network().reference_positions();
    for (std::size_t i = 0; i < X.size(); ++i) {
      const Eigen::Vector3d d = Eigen::Vector3d(X.x[i], X.y[i], X.z[i]) - model.reference_center;
      if (d.norm() <= reach) model.interface_nodes.push_back(static_cast<std::int64_t>(i));
    }
    // advance() gathers their final r and v into the reply from its last sweep.
    model.solver->set_gathered_nodes(model.interface_nodes);
  }
  model.build_seconds = clock.seconds();
  return model;
}

proto::SolverPlan solid_plan(const SolidModelSetup& model) {
  const SpringNetwork& network = model.solver->network();
  proto::SolverPlan plan;
  plan.set_node_count(static_cast<std::int64_t>(network.node_count()));
  plan.set_active_node_count(static_cast<std::int64_t>(network.node_count()));
  plan.set_bond_count(static_cast<std::int64_t>(network.bond_count()));
  plan.set_substeps(model.stability.substeps);
  plan.set_time_step(model.stability.lsm_time_step);
  plan.set_max_angular_frequency(model.stability.omega_max);
  plan.set_stability_limit_time_step(model.stability.stability_limit_dt);
  // 4 NodeArrays of state + reference + external force (3 doubles each) + 18 int32 neighbours.
  const std::int64_t n = plan.node_count();
  // (+ 2 doubles per node for the surface correction's scales and half constants).
  const bool scaled = !network.stiffness_scales().empty();
  plan.set_memory_bytes(n * (6 * 3 * 8 + 18 * 4 + (scaled ? 16 : 0)));
  std::ostringstream s;
  s << "lattice spring shell: " << n << " nodes, " << plan.bond_count() << " springs (k = "
    << network.spring_constant() << ", M = " << network.node_mass() << "), omega_max = "
    << model.stability.omega_max << ", " << plan.substeps() << " LSM substeps of dt = "
    << plan.time_step() << " (stability limit " << plan.stability_limit_time_step() << ")";
  if (scaled) {
    const auto& sc = network.stiffness_scales();
    const auto [lo, hi] = std::minmax_element(sc.begin(), sc.end());
    s << ", membrane surface correction (node scales " << *lo << " ... " << *hi << ")";
  }
  if (!model.interface_nodes.empty()) s << ", " << model.interface_nodes.size() << " interface nodes";
  if (const auto& wall = model.solver->wall())
    s << ", " << wall->describe() << " evaluated at every LSM step"
      << (network.plane_sweep() ? " on the node planes near it" : "")
      << (model.solver->adaptive_substeps()
              ? "; more substeps per coupling step while nodes are near the wall (U'')"
              : "; substeps fixed by the scene, checked against U'' every step");
  plan.set_description(s.str());
  return plan;
}

proto::SolidObservables solid_observables(const SolidModelSetup& model) {
  const SolidObservables o = model.solver->observables(model.reference_center);
  proto::SolidObservables out;
  out.set_mean_radial_displacement(o.mean_radial_displacement);
  set_vec3(out.mutable_mean_velocity(), o.mean_velocity);
  set_vec3(out.mutable_center_of_mass(), o.center_of_mass);
  out.set_kinetic_energy(o.kinetic_energy);
  out.set_elastic_energy(o.elastic_energy);
  out.set_substeps(o.substeps);
  if (model.solver->wall()) {
    out.set_contact_nodes(o.contact_nodes);
    out.set_wall_force(o.wall_force);
    out.set_wall_energy(o.wall_energy);
  }
  // The guard of the wall checks the nodes near it; this catches a blow-up anywhere else.
  LBMLSM_CHECK(std::isfinite(o.kinetic_energy + o.elastic_energy + o.wall_energy),
               "lattice spring solver: the shell's energy is not finite (kinetic "
                   << o.kinetic_energy << ", elastic " << o.elastic_energy << ", wall "
                   << o.wall_energy << ") at t = " << model.solver->time()
                   << ": the solid is unstable; use more shell { substeps }");
  return out;
}

namespace {

/// The interface nodes' positions and velocities, the reply's two array frames.
/// Gathered straight into the channel's frames (its shared segment over ipc: no copy to send).
/// The velocity is the LSM's v(t + 1) (coupling.wall_velocity END_OF_STEP, the paper), or with
/// `start` (STEP_MEAN: the interface positions x(t) at the step's start, 3n node-major) the
/// mean over the step, (x(t + 1) - x(t)) / dt: the velocity with which the fluid's damping of
/// the wall (the -2 rho_0 a_i e_i.u_b / c_s^2 of Eqs. 12 and 14) does the work F.dx <= 0 on
/// the solid that the constant force of the step does (docs/stability.md, "Light shells").
void fill_interface_state(const SolidModelSetup& model, const std::vector<double>* start,
                          std::vector<ArrayFrame>& arrays, Channel& channel) {
  const NodeArrays& x = model.solver->positions();
  const NodeArrays& v = model.solver->velocities();
  const std::size_t values = 3 * model.interface_nodes.size();
  arrays.push_back(gather_xyz(x.x, x.y, x.z, model.interface_nodes, channel.new_array(values)));
  if (!start) {
    arrays.push_back(gather_xyz(v.x, v.y, v.z, model.interface_nodes, channel.new_array(values)));
    return;
  }
  LBMLSM_ASSERT(start->size() == values);
  const double* end = arrays[0].data();
  ArrayFrame mean = channel.new_array(values);
  const double inverse_dt = 1.0 / model.solver->coupling_time_step();
  for (std::size_t i = 0; i < values; ++i) mean.data()[i] = (end[i] - (*start)[i]) * inverse_dt;
  arrays.push_back(std::move(mean));
}

/// The interface nodes' positions, 3n node-major (x(t) at a step's start, for STEP_MEAN).
void gather_interface_positions(const SolidModelSetup& model, std::vector<double>& out) {
  const NodeArrays& x = model.solver->positions();
  out.resize(3 * model.interface_nodes.size());
  std::size_t at = 0;
  for (auto id : model.interface_nodes) {
    const auto i = static_cast<std::size_t>(id);
    out[at++] = x.x[i], out[at++] = x.y[i], out[at++] = x.z[i];
  }
}

/// One snapshot of the shell for ParaView: node positions, velocities, displacements and the
/// equivalent strain u_eq of Sec. III B (the colour of Figs. 7 and 10).
void write_solid_fields(const SolidModelSetup& model, const EquivalentStrain& strain,
                        std::int64_t step, FieldSeriesFile& file) {
  const NodeArrays& x = model.solver->positions();
  const NodeArrays& v = model.solver->velocities();
  const NodeArrays& X = model.solver->network().reference_positions();
  const std::size_t n = x.size();
  std::vector<float> xyz(3 * n), velocity(3 * n), displacement(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    const double p[3] = {x.x[i], x.y[i], x.z[i]}, u[3] = {v.x[i], v.y[i], v.z[i]},
                 r[3] = {X.x[i], X.y[i], X.z[i]};
    for (int c = 0; c < 3; ++c) {
      xyz[3 * i + c] = static_cast<float>(p[c]);
      velocity[3 * i + c] = static_cast<float>(u[c]);
      displacement[3 * i + c] = static_cast<float>(p[c] - r[c]);
    }
  }
  file.begin_point_snapshot(step, static_cast<double>(step), xyz);
  file.add_vector("velocity", velocity);
  file.add_vector("displacement", displacement);
  std::vector<double> u_eq;
  strain.compute(x, u_eq);
  file.add_scalar("u_eq", std::vector<float>(u_eq.begin(), u_eq.end()));
  file.end_snapshot();
}

NodeArrays interleaved_to_arrays(const std::vector<double>& xyz) {
  NodeArrays a;
  a.resize(xyz.size() / 3);
  for (std::size_t i = 0; i < a.size(); ++i)
    a.x[i] = xyz[3 * i], a.y[i] = xyz[3 * i + 1], a.z[i] = xyz[3 * i + 2];
  return a;
}

std::vector<double> arrays_to_interleaved(const NodeArrays& a) {
  std::vector<double> xyz(3 * a.size());
  for (std::size_t i = 0; i < a.size(); ++i)
    xyz[3 * i] = a.x[i], xyz[3 * i + 1] = a.y[i], xyz[3 * i + 2] = a.z[i];
  return xyz;
}

constexpr const char* kCheckpointFormat = "lbmlsm solid_solver checkpoint 1";

}  // namespace

void write_solid_checkpoint(const SolidModelSetup& model, std::int64_t step, const std::string& path) {
  const LatticeSpringSolver& solver = *model.solver;
  CheckpointFile file(path, CheckpointFile::Mode::kCreate);
  file.set_attribute("format", kCheckpointFormat);
  file.set_attribute("step", step);
  file.set_attribute("node_count", static_cast<std::int64_t>(solver.network().node_count()));
  file.set_attribute("lsm_steps", static_cast<std::int64_t>(solver.lsm_steps()));
  file.write("solid/positions", arrays_to_interleaved(solver.positions()), 3);
  file.write("solid/velocities", arrays_to_interleaved(solver.velocities()), 3);
  file.write("solid/external_forces", arrays_to_interleaved(solver.external_forces()), 3);
  if (solver.wall()) {
    // Eq. (19)'s switch state (the half-step velocity that decided it) and the coupling steps
    // (the adaptive substep count varies, so the LSM steps do not give the time).
    file.write("solid/wall_forces", solver.wall_forces(), 1);
    file.set_attribute("coupling_steps", static_cast<std::int64_t>(step));
  }
  file.close();
}

void restore_solid_checkpoint(SolidModelSetup& model, const std::string& path, std::int64_t step) {
  const CheckpointFile file(path, CheckpointFile::Mode::kRead);
  LBMLSM_CHECK(file.string_attribute("format") == kCheckpointFormat,
               "'" << path << "' is not a solid_solver checkpoint (format '"
                   << file.string_attribute("format") << "')");
  LBMLSM_CHECK(file.int_attribute("step") == step, "the solid checkpoint '"
                                                       << path << "' holds step " << file.int_attribute("step")
                                                       << ", the coupler restarts from step " << step);
  const auto n3 = static_cast<std::int64_t>(3 * model.solver->network().node_count());
  model.solver->restore_state(interleaved_to_arrays(file.read_doubles("solid/positions", n3)),
                              interleaved_to_arrays(file.read_doubles("solid/velocities", n3)),
                              interleaved_to_arrays(file.read_doubles("solid/external_forces", n3)),
                              file.int_attribute("lsm_steps"));
  if (model.solver->wall())
    model.solver->restore_wall_forces(
        file.read_doubles("solid/wall_forces",
                          static_cast<std::int64_t>(model.solver->network().node_count())),
        file.int_attribute("coupling_steps"));
}

const std::vector<std::string>& solid_capabilities() {
  static const std::vector<std::string> capabilities{
      "lattice_spring", "initial_radial_strain", "initial_velocity", "substeps", "wall", "surface_correction", "checkpoint",
      "implicit_coupling", "wall_velocity_step_mean"};
  return capabilities;
}

int run_solid_participant(const CouplerAddress& coupler, double connect_timeout_seconds) {
  return run_participant(
      "solid_solver", proto::ROLE_SOLID, coupler, solid_capabilities(),
      connect_timeout_seconds,
      [](Participant& link, const proto::Setup& setup, std::int64_t& step) {
        SolidModelSetup model = build_solid_model(setup.scenario(), setup.fluid_present());
        proto::Ready ready;
        *ready.mutable_plan() = solid_plan(model);
        // The interface always describes the initial state of the scene (also on a restart):
        // the fluid builds its model from it exactly as in the first run, then restores.
        auto* interface = ready.mutable_interface();
        interface->set_node_mass(model.solver->network().node_mass());
        const NodeArrays& X = model.solver->network().reference_positions();
        const NodeArrays& x0 = model.solver->positions();
        const NodeArrays& v0 = model.solver->velocities();
        for (auto id : model.interface_nodes) {
          interface->add_node_ids(id);
          const auto i = static_cast<std::size_t>(id);
          for (double value : {X.x[i], X.y[i], X.z[i]}) interface->add_reference_positions(value);
          for (double value : {x0.x[i], x0.y[i], x0.z[i]}) interface->add_initial_positions(value);
          for (double value : {v0.x[i], v0.y[i], v0.z[i]}) interface->add_initial_velocities(value);
        }
        if (!setup.restart_file().empty()) {
          restore_solid_checkpoint(model, setup.restart_file(), setup.restart_step());
          step = setup.restart_step();
        }
        *ready.mutable_solid_observables() = solid_observables(model);
        SolidGuards guards(*model.solver, model.interface_nodes);  // docs/stability.md
        guards.reset(step);
        // The reply's two interface frames: their segment made and first touched now, not in
        // steps 1 and 2 (Channel::reserve_arrays).
        link.channel().reserve_arrays(3 * model.interface_nodes.size(), 2);
        link.send_ready(ready);

        const int fields_every = setup.scenario().output().fields_every();
        std::unique_ptr<FieldSeriesFile> fields;
        std::unique_ptr<EquivalentStrain> strain;
        if (fields_every > 0 && !setup.output_directory().empty()) {
          fields = std::make_unique<FieldSeriesFile>(setup.output_directory(), "fields_solid");
          strain = std::make_unique<EquivalentStrain>(model.solver->network());
          write_solid_fields(model, *strain, step, *fields);  // step 0, or the restart step
        }
        NodeArrays& external = model.solver->external_forces();
        const auto& ids = model.interface_nodes;
        // Implicit coupling (docs/protocol.md, Sub-iterations): the state at each step's start
        // is kept, and a repeated step (iteration > 0) starts from it again. A step's field
        // snapshot waits until the step is accepted (the next step's first request, or Shutdown).
        const bool implicit = setup.scenario().coupling().has_implicit();
        SolidStepSnapshot snapshot;
        StepPosition position{step, 0, implicit};
        bool fields_pending = false;
        const bool step_mean = setup.scenario().coupling().wall_velocity() == proto::Coupling::STEP_MEAN;
        std::vector<double> start_positions;
        while (auto request = link.next_step(proto::Envelope::kSolidStep, position)) {
          const proto::SolidStep& request_step = request->envelope.solid_step();
          Stopwatch compute;
          if (implicit) {
            if (request_step.iteration() == 0) {
              if (fields_pending) write_solid_fields(model, *strain, step, *fields);
              fields_pending = false;
              snapshot.save(*model.solver, guards, step);
            } else {
              snapshot.restore(*model.solver, guards);
              step = snapshot.steps_done();
            }
          }
          // The parts of compute_seconds (StepTiming.compute_parts, summary.json): what the
          // solid does per coupling step besides the LSM steps (docs/performance.md).
          Stopwatch part;
          double forces_in = 0.0, lsm = 0.0, guard = 0.0, interface_out = 0.0, observe = 0.0;
          const ArrayFrame& forces = request->arrays[0];  // fluid_forces
          if (forces.size() > 0) {
            LBMLSM_CHECK(forces.size() == 3 * ids.size(),
                         "protocol error: " << forces.size() << " fluid force values for "
                                            << ids.size() << " interface nodes (expected "
                                            << 3 * ids.size() << ")");
            // Copies the forces into `external` (and accumulates their work, checks the wall speed).
            guards.load_forces(request_step.step(), forces.data(), external);
          }
          if (step_mean) gather_interface_positions(model, start_positions);  // x(t)
          forces_in = part.seconds();
          part.restart();
          // Eq. (11), `substeps` times; the last substep's sweep also gives the elastic energy
          // of the observables (from its bond lengths) and, for END_OF_STEP, the reply's
          // interface positions and velocities (written into the channel's frames as each node
          // plane is done, instead of a gather over the state afterwards).
          const bool gather_in_step = !step_mean && !ids.empty();
          ArrayFrame out_positions, out_velocities;
          if (gather_in_step) {
            out_positions = link.channel().new_array(3 * ids.size());
            out_velocities = link.channel().new_array(3 * ids.size());
          }
          model.solver->advance(request_step.want_observables(),
                                gather_in_step ? out_positions.data() : nullptr,
                                gather_in_step ? out_velocities.data() : nullptr);
          lsm = part.seconds();
          part.restart();
          step = request_step.step();
          guards.after_step(step, step == setup.scenario().steps());
          guard = part.seconds();
          part.restart();
          CouplingMessage reply;
          proto::SolidState* state = reply.envelope.mutable_solid_state();
          state->set_step(step);
          if (gather_in_step) {
            reply.arrays.push_back(std::move(out_positions));
            reply.arrays.push_back(std::move(out_velocities));
          } else {  // STEP_MEAN, or empty frames without interface nodes
            fill_interface_state(model, step_mean ? &start_positions : nullptr, reply.arrays,
                                 link.channel());
          }
          interface_out = part.seconds();
          part.restart();
          if (request_step.want_observables()) *state->mutable_observables() = solid_observables(model);
          observe = part.seconds();
          auto& parts = *state->mutable_timing()->mutable_compute_parts();
          parts["forces_in"] = forces_in;
          parts["lsm"] = lsm;
          parts["guards"] = guard;
          parts["interface_out"] = interface_out;
          parts["observables"] = observe;
          // The state is written before the reply: when the coupler has the reply, the file is
          // complete.
          if (!request_step.checkpoint_file().empty())
            write_solid_checkpoint(model, step, request_step.checkpoint_file());
          state->set_iteration(request_step.iteration());
          position = StepPosition{step, request_step.iteration(), implicit};
          link.send_reply(reply, state->mutable_timing(), compute.seconds());
          if (fields && step % fields_every == 0) {
            if (implicit) fields_pending = true;
            else write_solid_fields(model, *strain, step, *fields);
          }
        }
        if (fields_pending) write_solid_fields(model, *strain, step, *fields);
        return static_cast<int>(kExitSuccess);
      });
}

}  // namespace lbmlsm::solid
