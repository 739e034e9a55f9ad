#include "fluid_process.hpp"

#include <omp.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>
#include <vector>

#include "lbmlsm/common/checkpoint_file.hpp"
#include "lbmlsm/common/field_series_file.hpp"
#include "lbmlsm/common/participant.hpp"
#include "lbmlsm/common/scene.hpp"
#include "lbmlsm/common/wire_checks.hpp"
#include "lbmlsm/common/stopwatch.hpp"
#include "lbmlsm/common/vec3.hpp"
#include "lbmlsm/fluid/d3q19.hpp"
#include "lbmlsm/fluid/fast_fluid_lattice.hpp"
#include "lbmlsm/fluid/fluid_guards.hpp"
#include "lbmlsm/fluid/reference_fluid_lattice.hpp"
#include "fluid_step_snapshot.hpp"
#include "scene_box.hpp"

namespace lbmlsm::fluid {

namespace {

std::string str(double v) {
  std::ostringstream s;
  s.precision(8);
  s << v;
  return s.str();
}

/// First positive zero of j1: the lowest radial mode of a rigid spherical cavity (Eq. B30).
constexpr double kFirstZeroOfJ1 = 4.493409457909064;

double spherical_j0(double x) { return std::abs(x) < 1e-8 ? 1.0 : std::sin(x) / x; }

}  // namespace

RelaxationParameters scene_relaxation(const proto::Scenario& scenario) {
  const proto::Fluid& f = scenario.fluid();
  try {
    return relaxation_from_viscosities(f.density(), f.shear_viscosity(), f.bulk_viscosity());
  } catch (const Error& e) {
    throw SceneFieldError({"fluid", "shear_viscosity"},
                          std::string("fluid { shear_viscosity: ") + str(f.shear_viscosity()) +
                              " bulk_viscosity: " + str(f.bulk_viscosity()) + " }: " + e.what());
  }
}

proto::SolverPlan fluid_plan(const proto::Scenario& scenario) {
  const Grid grid = scene_grid(scenario);
  const RelaxationParameters relaxation = scene_relaxation(scenario);
  const proto::Shell& shell = scenario.shell();
  const double b = shell.middle_radius() - 0.5 * shell.thickness();
  proto::SolverPlan plan;
  plan.set_node_count(grid.size());
  plan.set_active_node_count(static_cast<std::int64_t>(4.0 / 3.0 * M_PI * b * b * b));
  plan.set_time_step(1);
  // One distribution array (19 doubles per node, AA pattern) + node types + link lists.
  plan.set_memory_bytes(static_cast<std::int64_t>(grid.size()) * (19 * 8 + 1) +
                        static_cast<std::int64_t>(4.0 * M_PI * b * b * 10 * 96));
  std::ostringstream s;
  s << "D3Q19 LBM (" << (scenario.fluid().kernel() == proto::Fluid::REFERENCE ? "reference" : "fast")
    << " kernel): box " << grid.nx() << " x " << grid.ny() << " x " << grid.nz() << " at ("
    << grid.origin().x() << ", " << grid.origin().y() << ", " << grid.origin().z() << "), about "
    << plan.active_node_count() << " fluid nodes, lambda = " << relaxation.lambda
    << ", lambda_B = " << relaxation.lambda_bulk;
  plan.set_description(s.str());
  return plan;
}

FluidModel::FluidModel(const proto::Scenario& scenario, const proto::InterfaceNodes& interface,
                       double verlet_skin)
    : scenario_(scenario), center_(to_eigen(scenario.shell().center())) {
  const Grid grid = scene_grid(scenario);
  const RelaxationParameters relaxation = scene_relaxation(scenario);
  const proto::Fluid& f = scenario.fluid();
  if (f.kernel() == proto::Fluid::REFERENCE) {
    lattice_ = std::make_unique<ReferenceFluidLattice>(grid, f.density(), relaxation);
  } else {
    lattice_ = std::make_unique<FastFluidLattice>(grid, f.density(), relaxation);
  }
  // Sizes and values first: ShellCoupling reads 3n values from each array.
  check_interface_nodes(interface, "the solid (interface in the coupler's setup)");
  const int n3 = interface.reference_positions_size();
  LBMLSM_CHECK(n3 > 0 && interface.initial_positions_size() == n3,
               "the solid sent " << n3 / 3 << " interface nodes with "
                                 << interface.initial_positions_size() / 3
                                 << " initial positions; the fluid needs both");
  std::vector<double> reference(interface.reference_positions().begin(),
                                interface.reference_positions().end());
  coupling_ = std::make_unique<ShellCoupling>(*lattice_, std::move(reference),
                                              scenario.coupling().cutoff(), center_, verlet_skin);
  coupling_->initialize(interface.initial_positions().data());
  node_ids_.assign(interface.node_ids().begin(), interface.node_ids().end());
  if (node_ids_.size() != static_cast<std::size_t>(n3 / 3)) {  // a participant without ids
    node_ids_.resize(static_cast<std::size_t>(n3 / 3));
    for (std::size_t k = 0; k < node_ids_.size(); ++k) node_ids_[k] = static_cast<std::int64_t>(k);
  }
  initial_centroid_ = centroid(interface.initial_positions().data());
  initial_positions_.assign(interface.initial_positions().begin(), interface.initial_positions().end());
  setup_positions_ = initial_positions_;
  setup_velocities_.assign(interface.initial_velocities().begin(), interface.initial_velocities().end());

  // Initial fluid: f_eq(ρ_0 (1 + δ j0(k r)), v_0) on every fluid node; k puts the lowest
  // rigid-cavity mode's node of j0' at the inner radius b (Eq. B30).
  const double b = scenario.shell().middle_radius() - 0.5 * scenario.shell().thickness();
  const double k = kFirstZeroOfJ1 / b;
  // v_0: fluid.initial_velocity, else the shell's own initial velocity (shell and enclosed fluid
  // move together at t = 0; for a prescribed translation its velocity).
  const Eigen::Vector3d v0 = fluid_initial_velocity(scenario);
  double best = 1e300;
  for (Index node = 0; node < grid.size(); ++node) {
    const double r = (grid.position(node) - center_).norm();
    if (r < best) best = r, start_center_node_ = node;
    if (lattice_->node_type(node) != NodeType::FLUID) continue;
    const double density = f.density() * (1.0 + f.initial_density_perturbation() * spherical_j0(k * r));
    lattice_->set_equilibrium(node, density, v0);
  }
  const std::vector<double> initial_velocities(interface.initial_velocities().begin(),
                                               interface.initial_velocities().end());
  last_report_ = coupling_->prepare_step(interface.initial_positions().data(),
                                         initial_velocities.data());
  last_report_.created = last_report_.destroyed = 0;
  center_node_ = start_center_node_;
  current_center_ = center_;
}

Eigen::Vector3d FluidModel::centroid(const double* positions) const {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();  // fixed (index) order: deterministic
  for (std::size_t k = 0; k < node_ids_.size(); ++k)
    sum += Eigen::Vector3d(positions[3 * k], positions[3 * k + 1], positions[3 * k + 2]);
  return sum / static_cast<double>(node_ids_.size());
}

bool FluidModel::inside_box(const double* positions) const {
  // check_inside_box()'s test (every coordinate within [low + 1, high − 1]; NaN fails it) as a
  // count of failing coordinates, exact in any order, so it vectorises: the flat array in
  // groups of 8 nodes (24 coordinates), against bounds repeating x, y, z.
  const Grid& grid = lattice_->grid();
  const Eigen::Vector3d low = grid.origin();
  const Eigen::Vector3d high = low + Eigen::Vector3d(grid.nx() - 1, grid.ny() - 1, grid.nz() - 1);
  constexpr std::size_t kGroup = 24;
  double lo[kGroup], hi[kGroup];
  for (std::size_t j = 0; j < kGroup; ++j)
    lo[j] = low[static_cast<Eigen::Index>(j % 3)] + 1, hi[j] = high[static_cast<Eigen::Index>(j % 3)] - 1;
  const std::size_t m = 3 * node_ids_.size(), whole = m / kGroup * kGroup;
  std::int64_t outside = 0;
  for (std::size_t i = 0; i < whole; i += kGroup) {
    const double* p = positions + i;
#pragma omp simd reduction(+ : outside)
    for (std::size_t j = 0; j < kGroup; ++j) outside += !((p[j] >= lo[j]) & (p[j] <= hi[j]));
  }
  for (std::size_t i = whole; i < m; ++i) outside += !((positions[i] >= lo[i % 3]) & (positions[i] <= hi[i % 3]));
  return outside == 0;
}

void FluidModel::sum_interface(const double* positions, const double* forces) {
  // centroid() and Σ F (force_on_solid) in one pass: the same serial sums in index order as
  // centroid() and restore_checkpoint() (bit-identical), six independent chains at once.
  double sx = 0, sy = 0, sz = 0, fx = 0, fy = 0, fz = 0;
  const std::size_t n = node_ids_.size();
  for (std::size_t k = 0; k < n; ++k) {
    sx += positions[3 * k], sy += positions[3 * k + 1], sz += positions[3 * k + 2];
    fx += forces[3 * k], fy += forces[3 * k + 1], fz += forces[3 * k + 2];
  }
  last_force_ = Eigen::Vector3d(fx, fy, fz);
  track_center(Eigen::Vector3d(sx, sy, sz) / static_cast<double>(n));
}

void FluidModel::track_center(const double* positions) { track_center(centroid(positions)); }

void FluidModel::track_center(const Eigen::Vector3d& centroid) {
  // The lattice node nearest the start centre, shifted by whole nodes with the capsule (the
  // interface nodes' centroid): a translating capsule's centre stays a fluid node. Exactly the
  // start node while the centroid has moved less than half a node (breathing, rigid shells).
  const Eigen::Vector3d shift = centroid - initial_centroid_;
  current_center_ = center_ + shift;
  auto c = lattice_->grid().coordinates(start_center_node_);
  const auto& n = lattice_->grid().dimensions();
  for (int d = 0; d < 3; ++d) {
    c[static_cast<std::size_t>(d)] += static_cast<int>(std::lround(shift[d]));
    if (c[static_cast<std::size_t>(d)] < 0 || c[static_cast<std::size_t>(d)] >= n[static_cast<std::size_t>(d)]) {
      center_node_ = -1;
      return;
    }
  }
  center_node_ = lattice_->grid().index(c[0], c[1], c[2]);
}

void FluidModel::step(const double* positions, const double* velocities, double* forces,
                      FluidMoments* moments) {
  ++steps_done_;
  // The box must hold the capsule (docs/scenarios.md): stop before the fluid reaches a face.
  // check_inside_box() names the node when the test fails.
  if (!inside_box(positions)) {
    check_inside_box(lattice_->grid(), positions, node_ids_, steps_done_, scenario_.fluid().has_box());
    LBMLSM_CHECK(false, "internal error: check_inside_box() found no node outside the box");
  }
  last_report_ = coupling_->prepare_step(positions, velocities);
  Stopwatch part;
  if (moments != nullptr) {
    *moments = lattice_->step_with_moments();
  } else {
    lattice_->step();
  }
  seconds_lattice_ = part.seconds();
  part.restart();
  coupling_->spread_forces(forces);
  seconds_eq16_ = part.seconds();
  // The centre (only the observables read it) and the force sum, after Eq. (16).
  sum_interface(positions, forces);
}

void FluidModel::add_compute_parts(proto::StepTiming* timing) const {
  auto& parts = *timing->mutable_compute_parts();
  const CouplingStepReport& r = last_report_;
  parts["classification"] = r.seconds_input + r.seconds_classify + r.seconds_geometry + r.seconds_lists;
  parts["eq13"] = r.seconds_wall_velocity;
  parts["lattice"] = seconds_lattice_;
  parts["eq16"] = seconds_eq16_;
}

proto::FluidObservables FluidModel::observables(const FluidMoments& m) const {
  // Mass, momentum and kinetic energy: one pass over the fluid nodes in fixed blocks of lattice
  // nodes (FluidMoments), bit-identical for any OMP_NUM_THREADS. A non-finite node (which the
  // guards stop at their next check) makes the sums NaN, as summing it would.
  proto::FluidObservables o;
  const bool finite = m.non_finite_node < 0;
  o.set_fluid_mass(finite ? m.mass : NAN);
  set_vec3(o.mutable_fluid_momentum(), finite ? m.momentum : Eigen::Vector3d(Eigen::Vector3d::Constant(NAN)));
  o.set_kinetic_energy(finite ? m.kinetic_energy : NAN);
  o.set_fluid_nodes(lattice_->fluid_node_count());
  o.set_created_nodes(last_report_.created);
  o.set_destroyed_nodes(last_report_.destroyed);
  o.set_created_mass(last_report_.created_total.mass);
  o.set_destroyed_mass(last_report_.destroyed_total.mass);
  set_vec3(o.mutable_created_momentum(), last_report_.created_total.momentum);
  set_vec3(o.mutable_destroyed_momentum(), last_report_.destroyed_total.momentum);
  o.set_center_density(center_node_ >= 0 && lattice_->node_type(center_node_) == NodeType::FLUID
                           ? lattice_->density(center_node_)
                           : NAN);
  const auto& links = lattice_->boundary_links();
  // The midpoints change only when update_geometry() rebuilds the links, which most steps do not
  // (none in 300 paper-scale breathing steps): read them from a compact copy, 3.5 MB instead of
  // the 14 MB of link structs at paper scale. The same Eigen::Vector3d values, so the same bits.
  if (midpoints_version_ != lattice_->geometry_version() || link_midpoints_.size() != links.size()) {
    link_midpoints_.resize(links.size());
    for (std::size_t l = 0; l < links.size(); ++l) link_midpoints_[l] = links[l].midpoint;
    midpoints_version_ = lattice_->geometry_version();
  }
  const Eigen::Vector3d* midpoints = link_midpoints_.data();
  // Σ |midpoint − C| in fixed blocks of links, OpenMP over the blocks, the block sums added in
  // block order: bit-identical for any thread count (one serial sum cost ~0.4 ms at paper
  // scale, 145 k links).
  constexpr std::int64_t kLinkBlock = 4096;
  const auto link_count = static_cast<std::int64_t>(links.size());
  const std::int64_t link_blocks = (link_count + kLinkBlock - 1) / kLinkBlock;
  std::vector<double> partial(static_cast<std::size_t>(link_blocks), 0.0);
  const Eigen::Vector3d centre = current_center_;
#pragma omp parallel for schedule(static) if (link_blocks > 4)
  for (std::int64_t b = 0; b < link_blocks; ++b) {
    double sum = 0;
    const std::int64_t end = std::min(link_count, (b + 1) * kLinkBlock);
    for (std::int64_t l = b * kLinkBlock; l < end; ++l)
      sum += (midpoints[l] - centre).norm();
    partial[static_cast<std::size_t>(b)] = sum;
  }
  double radius = 0;
  for (const double p : partial) radius += p;
  o.set_boundary_links(static_cast<std::int64_t>(links.size()));
  o.set_mean_link_radius(links.empty() ? 0.0 : radius / static_cast<double>(links.size()));
  set_vec3(o.mutable_force_on_solid(), last_force_);
  return o;
}

void FluidModel::write_fields(std::int64_t step, FieldSeriesFile& file) const {
  const Grid& grid = lattice_->grid();
  const auto n = static_cast<std::size_t>(grid.size());
  std::vector<float> density(n, 0.0f), velocity(3 * n, 0.0f), type(n);
  for (std::size_t node = 0; node < n; ++node) {
    const auto index = static_cast<Index>(node);
    const NodeType t = lattice_->node_type(index);
    type[node] = static_cast<float>(static_cast<int>(t));
    if (t != NodeType::FLUID) continue;
    density[node] = static_cast<float>(lattice_->density(index));
    const Eigen::Vector3d u = lattice_->velocity(index);
    for (int c = 0; c < 3; ++c) velocity[3 * node + c] = static_cast<float>(u[c]);
  }
  file.begin_lattice_snapshot(step, static_cast<double>(step), grid.dimensions(), grid.origin());
  file.add_scalar("density", density);
  file.add_vector("velocity", velocity);
  file.add_scalar("node_type", type);  // 0 fluid, 1 solid, 2 inactive
  file.end_snapshot();
}

proto::SolverPlan FluidModel::plan() const {
  proto::SolverPlan plan = fluid_plan(scenario_);
  plan.set_active_node_count(lattice_->fluid_node_count());
  std::ostringstream s;
  s << plan.description() << "; " << lattice_->fluid_node_count() << " fluid nodes, "
    << lattice_->boundary_links().size() << " boundary links, "
    << coupling_->interface_node_count() << " interface LSM nodes, Verlet skin "
    << coupling_->skin();
  plan.set_description(s.str());
  return plan;
}

namespace {
constexpr const char* kCheckpointFormat = "lbmlsm fluid_solver checkpoint 1";
}

void FluidModel::write_checkpoint(std::int64_t step, const std::string& path, const double* positions,
                                  const double* velocities, const double* forces) const {
  const auto& types = lattice_->node_types();
  std::vector<std::uint8_t> type_bytes(types.size());
  std::vector<double> distributions;
  distributions.reserve(19 * static_cast<std::size_t>(lattice_->fluid_node_count()));
  double f[19];
  for (std::size_t node = 0; node < types.size(); ++node) {
    type_bytes[node] = static_cast<std::uint8_t>(types[node]);
    if (types[node] != NodeType::FLUID) continue;
    lattice_->get_distributions(static_cast<Index>(node), f);
    distributions.insert(distributions.end(), f, f + 19);
  }
  const auto n3 = static_cast<std::size_t>(3 * coupling_->interface_node_count());
  CheckpointFile file(path, CheckpointFile::Mode::kCreate);
  file.set_attribute("format", kCheckpointFormat);
  file.set_attribute("step", step);
  file.set_attribute("lattice_time", lattice_->time());
  file.set_attribute("kernel", lattice_->kernel_name());
  // The box, so that a restart into another box is refused with the reason (check_box()).
  const Grid& grid = lattice_->grid();
  file.write("fluid/box", std::vector<double>{grid.origin().x(), grid.origin().y(), grid.origin().z(),
                                              static_cast<double>(grid.nx()), static_cast<double>(grid.ny()),
                                              static_cast<double>(grid.nz())});
  file.write("fluid/node_types", type_bytes);
  file.write("fluid/distributions", distributions, 19);
  file.write("fluid/interface_positions", std::vector<double>(positions, positions + n3), 3);
  file.write("fluid/interface_velocities", std::vector<double>(velocities, velocities + n3), 3);
  file.write("fluid/forces", std::vector<double>(forces, forces + n3), 3);
  file.close();
}

void FluidModel::check_box(const CheckpointFile& file, const std::string& path) const {
  if (!file.has("fluid/box")) return;  // an older checkpoint: the node count check refuses another box
  const std::vector<double> box = file.read_doubles("fluid/box", 6);
  const Grid& grid = lattice_->grid();
  const bool same = box[0] == grid.origin().x() && box[1] == grid.origin().y() && box[2] == grid.origin().z() &&
                    box[3] == grid.nx() && box[4] == grid.ny() && box[5] == grid.nz();
  if (same) return;
  // The default box of a moving shell covers its path, v × steps (scene_box.cpp), so another
  // `steps` gives another box; the state of one box does not fit another, and the scene (hence
  // fluid.box) must not change on a restart.
  LBMLSM_CHECK(false, "the fluid checkpoint '"
                          << path << "' was written in a fluid box of " << box[3] << " x " << box[4] << " x "
                          << box[5] << " nodes from (" << box[0] << ", " << box[1] << ", " << box[2]
                          << "), but this scene's box is " << grid.nx() << " x " << grid.ny() << " x " << grid.nz()
                          << " from (" << grid.origin().x() << ", " << grid.origin().y() << ", "
                          << grid.origin().z()
                          << "): without fluid.box, the box of a moving shell is sized from its path (its speed "
                             "times `steps`, docs/scenarios.md), so a restart of it must keep the `steps` of the "
                             "run that wrote the checkpoint; to continue further, run from the start with more "
                             "steps or with a fluid.box that holds the longer path");
}

std::vector<double> FluidModel::restore_checkpoint(const std::string& path, std::int64_t step) {
  const CheckpointFile file(path, CheckpointFile::Mode::kRead);
  LBMLSM_CHECK(file.string_attribute("format") == kCheckpointFormat,
               "'" << path << "' is not a fluid_solver checkpoint (format '"
                   << file.string_attribute("format") << "')");
  LBMLSM_CHECK(file.int_attribute("step") == step, "the fluid checkpoint '"
                                                       << path << "' holds step " << file.int_attribute("step")
                                                       << ", the coupler restarts from step " << step);
  check_box(file, path);
  const auto n3 = static_cast<std::int64_t>(3 * coupling_->interface_node_count());
  const auto size = static_cast<std::int64_t>(lattice_->grid().size());
  const std::vector<double> positions = file.read_doubles("fluid/interface_positions", n3);
  const std::vector<double> velocities = file.read_doubles("fluid/interface_velocities", n3);
  std::vector<double> forces = file.read_doubles("fluid/forces", n3);
  const std::vector<std::uint8_t> types = file.read_uint8s("fluid/node_types", size);
  // The node classification is a function of the LSM node positions (Sec. II C), so
  // reclassifying from the initial state with the checkpoint's positions gives the node types
  // the run had; checked, because node creation in layers could in principle depend on history.
  // A capsule that travelled is moved there in steps of at most half a node, as the run moved
  // it: in one jump its new cavity would lie partly outside the old fluid region (vacuum, never
  // turned into fluid) and the check below would refuse the restart.
  double moved = 0;
  for (std::size_t i = 0; i < positions.size(); i += 3)
    moved = std::max(moved, Eigen::Vector3d(positions[i] - initial_positions_[i],
                                            positions[i + 1] - initial_positions_[i + 1],
                                            positions[i + 2] - initial_positions_[i + 2])
                                .norm());
  const int moves = std::max(1, static_cast<int>(std::ceil(moved / 0.5)));
  std::vector<double> between(positions.size());
  for (int m = 1; m < moves; ++m) {  // the last move is to the checkpoint's positions exactly
    const double t = static_cast<double>(m) / moves;
    for (std::size_t i = 0; i < positions.size(); ++i)
      between[i] = initial_positions_[i] + t * (positions[i] - initial_positions_[i]);
    coupling_->prepare_step(between.data(), velocities.data());
  }
  last_report_ = coupling_->prepare_step(positions.data(), velocities.data());
  setup_positions_ = positions;
  setup_velocities_ = velocities;
  steps_done_ = step;
  track_center(positions.data());
  last_report_.created = last_report_.destroyed = 0;
  last_report_.created_total = last_report_.destroyed_total = MassMomentum{};
  const auto& now = lattice_->node_types();
  for (std::size_t node = 0; node < now.size(); ++node) {
    LBMLSM_CHECK(static_cast<std::uint8_t>(now[node]) == types[node],
                 "cannot restore '" << path << "': lattice node " << node << " is "
                                    << static_cast<int>(now[node])
                                    << " after reclassification but was "
                                    << static_cast<int>(types[node]) << " in the checkpoint");
  }
  const std::vector<double> distributions =
      file.read_doubles("fluid/distributions", 19 * static_cast<std::int64_t>(lattice_->fluid_node_count()));
  lattice_->restore_time(file.int_attribute("lattice_time"));
  std::size_t k = 0;
  for (std::size_t node = 0; node < now.size(); ++node) {
    if (now[node] != NodeType::FLUID) continue;
    lattice_->set_distributions(static_cast<Index>(node), distributions.data() + 19 * k);
    ++k;
  }
  last_force_.setZero();
  for (std::size_t i = 0; i < forces.size(); i += 3)
    last_force_ += Eigen::Vector3d(forces[i], forces[i + 1], forces[i + 2]);
  return forces;
}

const std::vector<std::string>& fluid_capabilities() {
  static const std::vector<std::string> capabilities{
      "d3q19", "ladd_mrt", "initial_velocity", "fluid.initial_density_perturbation", "checkpoint",
      "implicit_coupling"};
  return capabilities;
}

int run_fluid_participant(const CouplerAddress& coupler, double connect_timeout_seconds,
                          double verlet_skin) {
  return run_participant(
      "fluid_solver", proto::ROLE_FLUID, coupler, fluid_capabilities(),
      connect_timeout_seconds,
      [verlet_skin](Participant& link, const proto::Setup& setup, std::int64_t& step) {
        FluidModel model(setup.scenario(), setup.interface(), verlet_skin);
        const int n3 = setup.interface().reference_positions_size();
        if (!setup.restart_file().empty()) {
          model.restore_checkpoint(setup.restart_file(), setup.restart_step());
          step = setup.restart_step();
        }
        FluidGuards guards(model.lattice());  // docs/stability.md
        guards.reset(step);
        proto::Ready ready;
        *ready.mutable_plan() = model.plan();
        *ready.mutable_fluid_observables() = model.observables();
        // The reply's force frame: its segment made and first touched now (Channel::reserve_arrays).
        link.channel().reserve_arrays(static_cast<std::size_t>(n3), 1);
        link.send_ready(ready);
        const int fields_every = setup.scenario().output().fields_every();
        std::unique_ptr<FieldSeriesFile> fields;
        if (fields_every > 0 && !setup.output_directory().empty()) {
          fields = std::make_unique<FieldSeriesFile>(setup.output_directory(), "fields_fluid");
          model.write_fields(step, *fields);  // step 0, or the restart step
        }
        // Implicit coupling (docs/protocol.md, Sub-iterations): the state at each step's start
        // is kept, and a repeated step (iteration > 0) starts from it again. The interface state
        // a step starts from is the previous request's (moved, not copied); a step's field
        // snapshot waits until the step is accepted (the next step's first request, or Shutdown).
        const bool implicit = setup.scenario().coupling().has_implicit();
        FluidStepSnapshot snapshot;
        StepPosition position{step, 0, implicit};
        ArrayFrame start_positions, start_velocities;
        bool started = false, fields_pending = false;
        while (auto request = link.next_step(proto::Envelope::kFluidStep, position)) {
          const proto::FluidStep& s = request->envelope.fluid_step();
          const ArrayFrame &positions = request->arrays[0], &velocities = request->arrays[1];
          LBMLSM_CHECK(positions.size() == static_cast<std::size_t>(n3) &&
                           velocities.size() == static_cast<std::size_t>(n3),
                       "protocol error: " << positions.size() << " positions and " << velocities.size()
                                          << " velocities for " << n3 / 3 << " interface nodes");
          Stopwatch compute;
          // Eq. (16) writes the forces straight into the reply's frame (its shared segment over
          // ipc): no 5 MB copy at paper scale.
          CouplingMessage reply;
          reply.arrays.push_back(link.channel().new_array(static_cast<std::size_t>(n3)));
          double* forces = reply.arrays.back().data();
          if (implicit) {
            if (s.iteration() == 0) {
              if (fields_pending) model.write_fields(step, *fields);
              fields_pending = false;
              snapshot.save(model, guards, step, started ? start_positions.data() : model.setup_positions().data(),
                            started ? start_velocities.data() : model.setup_velocities().data());
            } else {
              snapshot.restore(model, guards);
              step = snapshot.steps_done();
            }
          }
          // One reading of the moments of the state after the step, for the guards and the
          // observables when either wants it, fused into the lattice step: the pass over the
          // 19 populations then reads them from the caches, right behind the collision.
          const bool last = s.step() == setup.scenario().steps();
          std::optional<FluidMoments> moments;
          if (s.want_observables() || guards.check_due(s.step(), last)) moments.emplace();
          try {
            model.step(positions.data(), velocities.data(), forces, moments ? &*moments : nullptr);
          } catch (const Error& e) {
            throw Error(guards.diagnose(s.step(), e.what()));  // names Mach, density, node
          }
          step = s.step();
          const std::string warning = guards.after_step(step, model.last_report(), last,
                                                        moments ? &*moments : nullptr);
          if (!warning.empty()) std::fprintf(stderr, "fluid_solver: %s\n", warning.c_str());
          proto::FluidForces* out = reply.envelope.mutable_fluid_forces();
          out->set_step(step);
          if (s.want_observables()) *out->mutable_observables() = model.observables(*moments);
          if (!s.checkpoint_file().empty())
            model.write_checkpoint(step, s.checkpoint_file(), positions.data(), velocities.data(),
                                   forces);
          model.add_compute_parts(out->mutable_timing());
          out->set_iteration(s.iteration());
          position = StepPosition{step, s.iteration(), implicit};
          link.send_reply(reply, out->mutable_timing(), compute.seconds());
          if (fields && step % fields_every == 0) {
            if (implicit) fields_pending = true;
            else model.write_fields(step, *fields);
          }
          if (implicit) {  // the start of the next step, if this iteration is accepted
            start_positions = std::move(request->arrays[0]);
            start_velocities = std::move(request->arrays[1]);
            started = true;
          }
        }
        if (fields_pending) model.write_fields(step, *fields);
        return static_cast<int>(kExitSuccess);
      });
}

}  // namespace lbmlsm::fluid
