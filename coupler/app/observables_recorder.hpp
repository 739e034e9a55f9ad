#pragma once
/// @file observables_recorder.hpp
/// DIR/observables.h5: the time series the participants report (docs/output.md). The coupler is
/// the only writer, so a replacement solver gets the file for free by filling the observable
/// messages of coupling.proto. Rows are flushed at least every `flush_seconds` of wall time, so
/// the file stays readable up to the last flush when a run dies.
#include <string>

#include "lbmlsm/common/stopwatch.hpp"
#include "lbmlsm/common/time_series_file.hpp"
#include "lbmlsm/proto/coupling.pb.h"

namespace lbmlsm::coupler {

class ObservablesRecorder {
 public:
  /// wall_present adds the wall columns (contact_nodes, wall_force, wall_energy, total_energy).
  ObservablesRecorder(const std::string& path, bool fluid_present, const std::string& scene_text,
                      double flush_seconds = 1.0, bool wall_present = false);

  /// One row: the solid's (and, with a fluid, the fluid's) observables after `step`.
  void record(std::int64_t step, double time, const proto::SolidObservables& solid,
              const proto::FluidObservables* fluid);
  void flush() { file_.flush(); }

  /// The recorded mean radial displacement, for the frequency analysis.
  const std::vector<double>& times() const { return times_; }
  const std::vector<double>& mean_radial_displacement() const { return mean_radial_displacement_; }
  /// The fluid density at the shell centre (rigid-cavity analysis) and the initial mean
  /// boundary-link radius (the effective wall radius of the bounce-back boundary).
  const std::vector<double>& center_density() const { return center_density_series_; }
  double initial_link_radius() const { return first_link_radius_; }
  double initial_fluid_nodes() const { return first_fluid_nodes_; }

 private:
  TimeSeriesFile file_;
  bool fluid_present_;
  bool wall_present_;
  double flush_seconds_;
  Stopwatch since_flush_;
  int step_, time_, mrd_, mean_velocity_, center_of_mass_, kinetic_, elastic_, solid_energy_;
  int fluid_mass_ = -1, fluid_momentum_ = -1, fluid_kinetic_ = -1, fluid_nodes_ = -1,
      created_ = -1, destroyed_ = -1, created_mass_ = -1, destroyed_mass_ = -1,
      center_density_ = -1, links_ = -1, link_radius_ = -1, force_on_solid_ = -1,
      created_momentum_ = -1, destroyed_momentum_ = -1;
  int contact_nodes_ = -1, wall_force_ = -1, wall_energy_ = -1, total_energy_ = -1, substeps_ = -1;
  std::vector<double> times_, mean_radial_displacement_, center_density_series_;
  double first_link_radius_ = 0;
  double first_fluid_nodes_ = 0;
};

}  // namespace lbmlsm::coupler
