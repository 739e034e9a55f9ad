#include "breathing_report.hpp"

#include <cmath>

#include "lbmlsm/analysis/breathing_modes.hpp"
#include "lbmlsm/analysis/frequency_estimator.hpp"

namespace lbmlsm::coupler {

namespace {
/// Every fitted mode of the matrix-pencil estimate, as written to summary.json.
std::vector<JsonObject> modes_json(const analysis::FrequencyEstimate& estimate) {
  std::vector<JsonObject> modes;
  for (const auto& m : estimate.modes) {
    JsonObject mode;
    mode.set("angular_frequency", m.angular_frequency)
        .set("damping_rate", m.damping_rate)
        .set("amplitude", m.amplitude)
        .set("phase", m.phase);
    modes.push_back(mode);
  }
  return modes;
}
}  // namespace

bool is_breathing_scene(const proto::Scenario& scenario) {
  return scenario.has_shell() && scenario.shell().initial_radial_strain() != 0.0 &&
         !scenario.has_wall();
}

void add_breathing_report(const proto::Scenario& scenario, const std::vector<double>& time,
                          const std::vector<double>& mean_radial_displacement, JsonObject& summary) {
  const proto::Shell& shell = scenario.shell();
  analysis::ShellParameters p;
  p.middle_radius = shell.middle_radius();
  p.thickness = shell.thickness();
  p.young_modulus = shell.young_modulus();
  p.density = shell.density();
  p.poisson_ratio = 0.25;  // the {100}+{110} spring network's only Poisson ratio (Sec. II B)
  const double fluid_sound_speed = 1.0 / std::sqrt(3.0);
  std::vector<double> analytic;
  std::string equation;
  if (scenario.has_fluid()) {
    analytic = analysis::filled_breathing_frequencies(p, scenario.fluid().density(),
                                                      fluid_sound_speed, 2);
    equation = "B27";
  } else {
    analytic = analysis::vacuo_breathing_frequencies(p, 2);
    equation = "B23";
  }
  summary.set("frequency_analytic_equation", equation);
  summary.set("frequency_analytic", analytic.empty() ? NAN : analytic.front());
  summary.set("frequency_analytic_branches", analytic);
  summary.set("lamb_frequency", analysis::lamb_frequency(p));
  summary.set("solid_sound_speed", analysis::longitudinal_sound_speed(p.young_modulus, p.density));
  summary.set("fluid_sound_speed", fluid_sound_speed);
  try {
    const analysis::FrequencyEstimate estimate =
        analysis::estimate_modes(time, mean_radial_displacement, 4);
    const analysis::OscillationMode& dominant = analysis::dominant_mode(estimate);
    const double measured = dominant.angular_frequency;
    summary.set("frequency_measured", measured);
    summary.set("damping_rate_measured", dominant.damping_rate);
    // Compare with the analytic branch nearest to the dominant mode: at large c_s/c_f the
    // second branch carries most of the amplitude (paper Fig. 6 discussion).
    std::size_t branch = 0;
    for (std::size_t k = 1; k < analytic.size(); ++k)
      if (std::abs(analytic[k] - measured) < std::abs(analytic[branch] - measured)) branch = k;
    const double reference = analytic.empty() ? NAN : analytic[branch];
    summary.set("frequency_analytic_matched", reference);
    summary.set("frequency_analytic_branch", static_cast<long long>(branch));
    summary.set("relative_error", (measured - reference) / reference);
    // The same dominant mode against the lowest branch, whichever branch it matched: a run that
    // should ring on the breathing branch but rings near the thickness mode shows up here.
    summary.set("relative_error_lowest_branch",
                analytic.empty() ? NAN : (measured - analytic.front()) / analytic.front());
    // Each analytic branch against the nearest measured mode (Fig. 6 plots both branches).
    std::vector<JsonObject> branches;
    for (std::size_t k = 0; k < analytic.size(); ++k) {
      const analysis::OscillationMode* nearest = nullptr;
      for (const auto& m : estimate.modes)
        if (m.angular_frequency > 0 &&
            (nearest == nullptr || std::abs(m.angular_frequency - analytic[k]) <
                                       std::abs(nearest->angular_frequency - analytic[k])))
          nearest = &m;
      JsonObject b;
      b.set("analytic", analytic[k]);
      if (nearest != nullptr) {
        b.set("measured", nearest->angular_frequency)
            .set("amplitude", nearest->amplitude)
            .set("relative_error", (nearest->angular_frequency - analytic[k]) / analytic[k]);
      }
      branches.push_back(b);
    }
    summary.set("branches", branches);
    JsonObject fit;
    fit.set("modes", modes_json(estimate))
        .set("offset", estimate.offset)
        .set("residual_rms", estimate.residual_rms)
        .set("signal_rms", estimate.signal_rms)
        .set("samples", estimate.samples)
        .set("duration", estimate.duration);
    summary.set("frequency_fit", fit);
  } catch (const std::exception& e) {
    summary.set_null("frequency_measured");
    summary.set_null("damping_rate_measured");
    summary.set_null("relative_error");
    summary.set_null("relative_error_lowest_branch");
    summary.set("frequency_error", std::string(e.what()));
  }
}

bool is_rigid_cavity_scene(const proto::Scenario& scenario) {
  return scenario.has_fluid() && scenario.fluid().initial_density_perturbation() != 0.0 &&
         scenario.shell().model() == proto::PRESCRIBED &&
         scenario.shell().prescribed().kind() == proto::PrescribedMotion::REST;
}

void add_cavity_report(const proto::Scenario& scenario, const std::vector<double>& time,
                       const std::vector<double>& center_density, double fluid_nodes,
                       double mean_link_radius, JsonObject& summary) {
  const double c_f = 1.0 / std::sqrt(3.0);
  // Every fluid node stands for one lattice cell, so the fluid's volume is fluid_nodes Δx³ and
  // the sphere of that volume is the cavity the lattice actually resolves (link bounce-back puts
  // the wall half-way along each link, i.e. on the cells' faces).
  const double b_volume = std::cbrt(3.0 * fluid_nodes / (4.0 * M_PI));
  const double b_nominal = scenario.shell().middle_radius() - 0.5 * scenario.shell().thickness();
  const auto analytic = analysis::rigid_cavity_frequencies(b_volume, c_f, 2);
  JsonObject cavity;
  cavity.set("effective_radius_volume", b_volume)
      .set("mean_link_radius", mean_link_radius)
      .set("nominal_inner_radius", b_nominal)
      .set("frequency_analytic", analytic.front())
      .set("frequency_analytic_link_radius", analysis::rigid_cavity_frequencies(mean_link_radius, c_f, 1).front())
      .set("frequency_analytic_nominal_radius", analysis::rigid_cavity_frequencies(b_nominal, c_f, 1).front());
  try {
    const auto estimate = analysis::estimate_modes(time, center_density, 4);
    // Frequency and damping of the same mode: the oscillating one of largest amplitude
    // (modes.front() may be a non-oscillating exponential or a weaker mode).
    const analysis::OscillationMode& mode = analysis::dominant_mode(estimate);
    const double measured = mode.angular_frequency;
    cavity.set("frequency_measured", measured)
        .set("damping_rate_measured", mode.damping_rate)
        .set("relative_error", (measured - analytic.front()) / analytic.front());
    cavity.set("modes", modes_json(estimate));
    // Sound absorption of the mode: Γ = (4η/3 + η_B) k² / (2ρ), k = ω / c_f.
    const proto::Fluid& f = scenario.fluid();
    const double k = analytic.front() / c_f;
    cavity.set("damping_rate_analytic",
               (4.0 * f.shear_viscosity() / 3.0 + f.bulk_viscosity()) * k * k / (2.0 * f.density()));
  } catch (const std::exception& e) {
    cavity.set("frequency_error", std::string(e.what()));
  }
  summary.set("rigid_cavity", cavity);
}

}  // namespace lbmlsm::coupler
