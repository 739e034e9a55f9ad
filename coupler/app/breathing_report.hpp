#pragma once
/// @file breathing_report.hpp
/// The breathing-mode check of a run (paper Sec. III A, Appendix B): the measured frequency of
/// the mean radial displacement against Eq. (B23) in vacuo or Eq. (B27) fluid-filled.
#include <vector>

#include "lbmlsm/common/json_object.hpp"
#include "lbmlsm/proto/scenario.pb.h"

namespace lbmlsm::coupler {

/// True for scenes that excite the breathing mode: an initial radial strain and no wall.
bool is_breathing_scene(const proto::Scenario& scenario);

/// Adds frequency_measured (the dominant mode), frequency_analytic (the lowest branch),
/// relative_error (against the branch nearest to the dominant mode, frequency_analytic_branch),
/// relative_error_lowest_branch and the details to `summary`.
/// Where the series is too short to measure a frequency, says so in "frequency_error".
void add_breathing_report(const proto::Scenario& scenario, const std::vector<double>& time,
                          const std::vector<double>& mean_radial_displacement, JsonObject& summary);

/// True for the rigid-cavity scene: a fluid with an initial density perturbation inside a
/// prescribed shell at rest (paper Eq. B30).
bool is_rigid_cavity_scene(const proto::Scenario& scenario);

/// Adds the rigid-cavity check: the frequency of the density at the centre against Eq. (B30),
/// j1(ω b / c_f) = 0, with b the radius of the sphere whose volume equals the fluid's
/// (`fluid_nodes` Δx³); the mean boundary-link radius and the nominal inner radius are reported
/// alongside.
void add_cavity_report(const proto::Scenario& scenario, const std::vector<double>& time,
                       const std::vector<double>& center_density, double fluid_nodes,
                       double mean_link_radius, JsonObject& summary);

}  // namespace lbmlsm::coupler
