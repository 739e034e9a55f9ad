#include "observables_recorder.hpp"

namespace lbmlsm::coupler {

ObservablesRecorder::ObservablesRecorder(const std::string& path, bool fluid_present,
                                         const std::string& scene_text, double flush_seconds,
                                         bool wall_present)
    : file_(path, "observables"),
      fluid_present_(fluid_present),
      wall_present_(wall_present),
      flush_seconds_(flush_seconds) {
  file_.set_root_attribute("scene", scene_text);
  file_.set_root_attribute("units", "lattice units: dx = dt = 1");
  step_ = file_.add_column("step", 1, "1", "coupling step (0 = initial state)", true);
  time_ = file_.add_column("time", 1, "dt", "lattice time");
  mrd_ = file_.add_column("mean_radial_displacement", 1, "dx",
                          "mean over LSM nodes of |x_i - c| - |X_i - C| (c: centre of mass)");
  mean_velocity_ = file_.add_column("mean_velocity", 3, "dx/dt", "mean LSM node velocity");
  center_of_mass_ = file_.add_column("center_of_mass", 3, "dx", "centre of mass of the shell");
  kinetic_ = file_.add_column("kinetic_energy", 1, "M dx^2/dt^2", "solid kinetic energy");
  elastic_ = file_.add_column("elastic_energy", 1, "M dx^2/dt^2", "spring energy, Eq. (8)");
  solid_energy_ = file_.add_column("solid_energy", 1, "M dx^2/dt^2", "kinetic + elastic");
  if (wall_present) {
    contact_nodes_ = file_.add_column("contact_nodes", 1, "1",
                                      "LSM nodes in contact with the wall (r_x < r_x,c; HARD: r_x < cutoff)", true);
    wall_force_ = file_.add_column("wall_force", 1, "M dx/dt^2", "total x force of the wall on the LSM nodes (Eqs. 18-19)");
    wall_energy_ = file_.add_column("wall_energy", 1, "M dx^2/dt^2", "wall potential energy (docs/scenarios.md)");
    total_energy_ = file_.add_column("total_energy", 1, "M dx^2/dt^2", "kinetic + elastic + wall");
    substeps_ = file_.add_column("substeps", 1, "1", "LSM substeps of the coupling step", true);
  }
  if (fluid_present) {
    fluid_mass_ = file_.add_column("fluid_mass", 1, "rho dx^3", "total mass of fluid nodes");
    fluid_momentum_ = file_.add_column("fluid_momentum", 3, "rho dx^4/dt", "total fluid momentum");
    fluid_kinetic_ = file_.add_column("fluid_kinetic_energy", 1, "rho dx^5/dt^2", "fluid kinetic energy");
    fluid_nodes_ = file_.add_column("fluid_nodes", 1, "1", "number of fluid LBM nodes", true);
    created_ = file_.add_column("created_nodes", 1, "1", "fluid nodes created this step", true);
    destroyed_ = file_.add_column("destroyed_nodes", 1, "1", "fluid nodes destroyed this step", true);
    created_mass_ = file_.add_column("created_mass", 1, "rho dx^3", "mass of the nodes created this step");
    destroyed_mass_ = file_.add_column("destroyed_mass", 1, "rho dx^3", "mass of the nodes destroyed this step");
    center_density_ = file_.add_column("center_density", 1, "rho", "fluid density at the node nearest the shell centre");
    links_ = file_.add_column("boundary_links", 1, "1", "fluid-wall links (Eq. 12)", true);
    link_radius_ = file_.add_column("mean_link_radius", 1, "dx", "mean distance of link midpoints from the shell centre");
    created_momentum_ = file_.add_column("created_momentum", 3, "rho dx^4/dt", "momentum of the nodes created this step");
    destroyed_momentum_ = file_.add_column("destroyed_momentum", 3, "rho dx^4/dt", "momentum of the nodes destroyed this step");
    force_on_solid_ = file_.add_column("force_on_solid", 3, "rho dx^4/dt^2", "total fluid force on the interface nodes (Eq. 16)");
  }
}

void ObservablesRecorder::record(std::int64_t step, double time, const proto::SolidObservables& s,
                                 const proto::FluidObservables* f) {
  file_.set(step_, static_cast<double>(step));
  file_.set(time_, time);
  file_.set(mrd_, s.mean_radial_displacement());
  const double v[3] = {s.mean_velocity().x(), s.mean_velocity().y(), s.mean_velocity().z()};
  file_.set(mean_velocity_, v);
  const double c[3] = {s.center_of_mass().x(), s.center_of_mass().y(), s.center_of_mass().z()};
  file_.set(center_of_mass_, c);
  file_.set(kinetic_, s.kinetic_energy());
  file_.set(elastic_, s.elastic_energy());
  file_.set(solid_energy_, s.kinetic_energy() + s.elastic_energy());
  if (wall_present_) {
    file_.set(contact_nodes_, static_cast<double>(s.contact_nodes()));
    file_.set(wall_force_, s.wall_force());
    file_.set(wall_energy_, s.wall_energy());
    file_.set(total_energy_, s.kinetic_energy() + s.elastic_energy() + s.wall_energy());
    file_.set(substeps_, static_cast<double>(s.substeps()));
  }
  if (fluid_present_ && f != nullptr) {
    file_.set(fluid_mass_, f->fluid_mass());
    const double p[3] = {f->fluid_momentum().x(), f->fluid_momentum().y(), f->fluid_momentum().z()};
    file_.set(fluid_momentum_, p);
    file_.set(fluid_kinetic_, f->kinetic_energy());
    file_.set(fluid_nodes_, static_cast<double>(f->fluid_nodes()));
    file_.set(created_, static_cast<double>(f->created_nodes()));
    file_.set(destroyed_, static_cast<double>(f->destroyed_nodes()));
    file_.set(created_mass_, f->created_mass());
    file_.set(destroyed_mass_, f->destroyed_mass());
    file_.set(center_density_, f->center_density());
    file_.set(links_, static_cast<double>(f->boundary_links()));
    file_.set(link_radius_, f->mean_link_radius());
    const double F[3] = {f->force_on_solid().x(), f->force_on_solid().y(), f->force_on_solid().z()};
    file_.set(force_on_solid_, F);
    const double pc[3] = {f->created_momentum().x(), f->created_momentum().y(), f->created_momentum().z()};
    const double pd[3] = {f->destroyed_momentum().x(), f->destroyed_momentum().y(), f->destroyed_momentum().z()};
    file_.set(created_momentum_, pc);
    file_.set(destroyed_momentum_, pd);
    if (center_density_series_.empty()) {
      first_link_radius_ = f->mean_link_radius();
      first_fluid_nodes_ = static_cast<double>(f->fluid_nodes());
    }
    center_density_series_.push_back(f->center_density());
  }
  file_.commit_row();
  times_.push_back(time);
  mean_radial_displacement_.push_back(s.mean_radial_displacement());
  if (since_flush_.seconds() >= flush_seconds_) {
    file_.flush();
    since_flush_.restart();
  }
}

}  // namespace lbmlsm::coupler
