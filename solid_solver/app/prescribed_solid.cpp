// prescribed_solid: a solid participant whose shell nodes move by a prescribed rigid law
// (proto/scenario.proto: PrescribedMotion). It has no springs: it exists so that the fluid can be
// tested alone inside the real process set-up, and it is the first alternative solid solver that
// speaks the protocol (docs/protocol.md).
#include <Eigen/Core>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <sstream>

#include "lbmlsm/common/command_line.hpp"
#include "lbmlsm/common/json_object.hpp"
#include "lbmlsm/common/participant.hpp"
#include "lbmlsm/common/scene.hpp"
#include "lbmlsm/common/stopwatch.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"

namespace {

using namespace lbmlsm;

/// The shell's nodes (same selection rule as the lattice spring solid) and the motion law
/// x_i(t) = C + s(t)(X_i − C) + d(t).
class PrescribedShell {
 public:
  PrescribedShell(const proto::Scenario& scenario, bool fluid_present) : scenario_(scenario) {
    const proto::Shell& shell = scenario.shell();
    LBMLSM_CHECK(shell.model() == proto::PRESCRIBED,
                 "shell.model = " << proto::SolidModel_Name(shell.model())
                                  << ": prescribed_solid only moves PRESCRIBED shells");
    if (scenario.has_wall())
      throw SceneFieldError({"wall"},
                            "wall: prescribed_solid does not implement walls (its nodes move by "
                            "the prescribed law, no force acts on them); remove the wall or use "
                            "the lattice spring shell (shell.model = LATTICE_SPRING)");
    const proto::PrescribedMotion& m = shell.prescribed();
    if (m.kind() == proto::PrescribedMotion::RADIAL_OSCILLATION) {
      if (!(std::abs(m.amplitude()) < 0.5))
        throw SceneFieldError({"shell", "prescribed", "amplitude"},
                              "shell.prescribed.amplitude = " + std::to_string(m.amplitude()) +
                                  " must lie in (-0.5, 0.5)");
      if (!std::isfinite(m.angular_frequency()))
        throw SceneFieldError({"shell", "prescribed", "angular_frequency"},
                              "shell.prescribed.angular_frequency must be finite");
    }
    center_ = {shell.center().x(), shell.center().y(), shell.center().z()};
    mass_ = shell.density();  // M = ρ_s Δx³
    const auto sites = solid::spherical_shell_sites(shell.middle_radius(), shell.thickness());
    const double reach = shell.middle_radius() - 0.5 * shell.thickness() + scenario.coupling().cutoff() + 2.0;
    for (std::size_t i = 0; i < sites.size(); ++i) {
      const Eigen::Vector3d offset = sites[i].cast<double>();
      reference_.push_back(center_ + offset);
      if (fluid_present && offset.norm() <= reach) interface_.push_back(static_cast<std::int64_t>(i));
    }
  }

  /// s(t), ds/dt, d(t), dd/dt of the motion law.
  void motion(double t, double& s, double& ds, Eigen::Vector3d& d, Eigen::Vector3d& dd) const {
    const proto::PrescribedMotion& m = scenario_.shell().prescribed();
    s = 1, ds = 0;
    d.setZero(), dd.setZero();
    if (m.kind() == proto::PrescribedMotion::TRANSLATION) {
      dd = {m.velocity().x(), m.velocity().y(), m.velocity().z()};
      d = dd * t;
    } else if (m.kind() == proto::PrescribedMotion::RADIAL_OSCILLATION) {
      s = 1 + m.amplitude() * std::sin(m.angular_frequency() * t);
      ds = m.amplitude() * m.angular_frequency() * std::cos(m.angular_frequency() * t);
    }
  }

  Eigen::Vector3d position(std::size_t i, double s, const Eigen::Vector3d& d) const {
    return center_ + s * (reference_[i] - center_) + d;
  }
  Eigen::Vector3d velocity(std::size_t i, double ds, const Eigen::Vector3d& dd) const {
    return ds * (reference_[i] - center_) + dd;
  }

  proto::SolidObservables observables(double t) const {
    double s, ds;
    Eigen::Vector3d d, dd;
    motion(t, s, ds, d, dd);
    const double n = static_cast<double>(reference_.size());
    Eigen::Vector3d com = Eigen::Vector3d::Zero(), mean_v = Eigen::Vector3d::Zero();
    double kinetic = 0;
    for (std::size_t i = 0; i < reference_.size(); ++i) {
      com += position(i, s, d);
      const Eigen::Vector3d v = velocity(i, ds, dd);
      mean_v += v;
      kinetic += 0.5 * mass_ * v.squaredNorm();
    }
    com /= n, mean_v /= n;
    double radial = 0;
    for (std::size_t i = 0; i < reference_.size(); ++i)
      radial += (position(i, s, d) - com).norm() - (reference_[i] - center_).norm();
    proto::SolidObservables o;
    o.set_mean_radial_displacement(radial / n);
    o.mutable_mean_velocity()->set_x(mean_v.x());
    o.mutable_mean_velocity()->set_y(mean_v.y());
    o.mutable_mean_velocity()->set_z(mean_v.z());
    o.mutable_center_of_mass()->set_x(com.x());
    o.mutable_center_of_mass()->set_y(com.y());
    o.mutable_center_of_mass()->set_z(com.z());
    o.set_kinetic_energy(kinetic);
    o.set_elastic_energy(0);
    return o;
  }

  /// The interface nodes' positions and velocities at time t (two array frames).
  void fill_state(double t, std::vector<ArrayFrame>& arrays) const {
    double s, ds;
    Eigen::Vector3d d, dd;
    motion(t, s, ds, d, dd);
    arrays.emplace_back(3 * interface_.size());
    arrays.emplace_back(3 * interface_.size());
    double* p = arrays[0].data();
    double* u = arrays[1].data();
    for (std::size_t k = 0; k < interface_.size(); ++k) {
      const auto i = static_cast<std::size_t>(interface_[k]);
      const Eigen::Vector3d x = position(i, s, d), v = velocity(i, ds, dd);
      for (int c = 0; c < 3; ++c) p[3 * k + c] = x[c], u[3 * k + c] = v[c];
    }
  }

  proto::SolverPlan plan() const {
    proto::SolverPlan plan;
    plan.set_node_count(static_cast<std::int64_t>(reference_.size()));
    plan.set_active_node_count(static_cast<std::int64_t>(reference_.size()));
    plan.set_substeps(1);
    plan.set_time_step(1);
    plan.set_memory_bytes(static_cast<std::int64_t>(reference_.size() * 3 * 8));
    std::ostringstream s;
    s << "prescribed shell (" << proto::PrescribedMotion::Kind_Name(scenario_.shell().prescribed().kind())
      << "): " << reference_.size() << " nodes";
    if (!interface_.empty()) s << ", " << interface_.size() << " interface nodes";
    plan.set_description(s.str());
    return plan;
  }

  proto::InterfaceNodes interface() const {
    proto::InterfaceNodes nodes;
    nodes.set_node_mass(mass_);
    std::vector<ArrayFrame> initial;
    fill_state(0.0, initial);
    nodes.mutable_initial_positions()->Add(initial[0].begin(), initial[0].end());
    nodes.mutable_initial_velocities()->Add(initial[1].begin(), initial[1].end());
    for (auto id : interface_) {
      nodes.add_node_ids(id);
      for (int c = 0; c < 3; ++c) nodes.add_reference_positions(reference_[static_cast<std::size_t>(id)][c]);
    }
    return nodes;
  }

  std::size_t interface_size() const { return interface_.size(); }

 private:
  proto::Scenario scenario_;
  Eigen::Vector3d center_;
  double mass_;
  std::vector<Eigen::Vector3d> reference_;
  std::vector<std::int64_t> interface_;
};

/// Hello capabilities: the prescribed motion only (no wall, no initial strain or velocity, no
/// checkpoint: the state is a function of t).
const std::vector<std::string> kCapabilities{"prescribed_motion"};

int run(const CouplerAddress& coupler, double connect_timeout_seconds) {
  return run_participant(
      "prescribed_solid", proto::ROLE_SOLID, coupler, kCapabilities, connect_timeout_seconds,
      [](Participant& link, const proto::Setup& setup, std::int64_t& step) {
        PrescribedShell shell(setup.scenario(), setup.fluid_present());
        proto::Ready ready;
        *ready.mutable_plan() = shell.plan();
        *ready.mutable_interface() = shell.interface();
        *ready.mutable_solid_observables() = shell.observables(0.0);
        link.send_ready(ready);
        while (auto request = link.next_step(proto::Envelope::kSolidStep, step)) {
          const proto::SolidStep& request_step = request->envelope.solid_step();
          const ArrayFrame& forces = request->arrays[0];  // fluid_forces
          LBMLSM_CHECK(forces.empty() || forces.size() == 3 * shell.interface_size(),
                       "protocol error: " << forces.size() << " force values for "
                                          << shell.interface_size() << " interface nodes");
          Stopwatch compute;
          step = request_step.step();
          CouplingMessage reply;
          proto::SolidState* state = reply.envelope.mutable_solid_state();
          state->set_step(step);
          shell.fill_state(static_cast<double>(step), reply.arrays);  // empty without interface nodes
          if (request_step.want_observables())
            *state->mutable_observables() = shell.observables(static_cast<double>(step));
          link.send_reply(reply, state->mutable_timing(), compute.seconds());
        }
        return static_cast<int>(kExitSuccess);
      });
}

}  // namespace

int main(int argc, char** argv) {
  CommandLine cli("prescribed_solid",
                  "A solid participant that moves the shell's nodes by a prescribed rigid law\n"
                  "(shell { model: PRESCRIBED prescribed { kind: REST|TRANSLATION|RADIAL_OSCILLATION } }).\n"
                  "Used to test the fluid alone inside the real process set-up. Normally started by\n"
                  "`scripts/lbmlsm run`.");
  add_participant_options(cli, "prescribed shell");
  try {
    if (!cli.parse(argc, argv)) return kExitSuccess;
    if (cli.has("check")) {
      LoadedScene scene = load_scene(cli.get("check"), cli.get_all("set"));
      validate_scene(scene);
      std::unique_ptr<PrescribedShell> shell;
      try {
        shell = std::make_unique<PrescribedShell>(scene.scenario(), scene.scenario().has_fluid());
      } catch (const SceneFieldError& e) {
        throw scene.located(e);
      }
      const proto::SolverPlan plan = shell->plan();
      JsonObject json;
      json.set("process", "prescribed_solid")
          .set("node_count", static_cast<long long>(plan.node_count()))
          .set("interface_nodes", static_cast<long long>(shell->interface_size()))
          .set("substeps", 1)
          .set("memory_bytes", static_cast<long long>(plan.memory_bytes()))
          .set("build_seconds", 0.0)
          .set("capabilities", kCapabilities)
          .set("description", plan.description());
      std::printf("%s\n", json.dump().c_str());
      return kExitSuccess;
    }
    require_usage(cli.has("coupler"), "prescribed_solid: --coupler ENDPOINT or --check SCENE is required");
    return run(coupler_address_from(cli), cli.get_double("connect-timeout"));
  } catch (const UsageError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "prescribed_solid: %s\n", e.what());
    return kExitError;
  }
}
