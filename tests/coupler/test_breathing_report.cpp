// The breathing and rigid-cavity reports of the coupler (coupler/app/breathing_report.cpp) on
// synthetic records whose modes are known exactly.
#include "breathing_report.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

namespace lbmlsm::coupler {
namespace {

// The first number stored under "key" in a dump() of the report.
double field(const std::string& json, const std::string& key) {
  const std::string tag = "\"" + key + "\": ";
  const std::size_t at = json.find(tag);
  EXPECT_NE(at, std::string::npos) << key << " missing in " << json;
  if (at == std::string::npos) return NAN;
  return std::strtod(json.c_str() + at + tag.size(), nullptr);
}

std::vector<double> steps(int n) {
  std::vector<double> t(n);
  for (int i = 0; i < n; ++i) t[i] = i;
  return t;
}

TEST(CavityReport, FrequencyAndDampingComeFromTheDominantOscillatingMode) {
  // A decaying non-oscillating part ten times larger than the oscillation: the fit sorts it
  // first (largest amplitude), but the cavity mode is the oscillating one, omega = 0.26 with
  // damping 0.002; the exponential decays at 0.05.
  proto::Scenario scene;
  scene.mutable_shell()->set_middle_radius(12);
  scene.mutable_shell()->set_thickness(4);
  scene.mutable_fluid()->set_density(1);
  scene.mutable_fluid()->set_shear_viscosity(0.02);
  scene.mutable_fluid()->set_bulk_viscosity(0.02);
  const std::vector<double> t = steps(600);
  std::vector<double> density(t.size());
  for (std::size_t i = 0; i < t.size(); ++i)
    density[i] = 1 + 0.01 * std::exp(-0.05 * t[i]) +
                 0.001 * std::exp(-0.002 * t[i]) * std::cos(0.26 * t[i]);
  JsonObject summary;
  add_cavity_report(scene, t, density, 4139, 9.97, summary);
  const std::string json = summary.dump();
  // Noise-free record: the fit recovers the modes to ~1e-10 (measured); 1e-8 allowed.
  EXPECT_NEAR(field(json, "frequency_measured"), 0.26, 1e-8) << json;
  EXPECT_NEAR(field(json, "damping_rate_measured"), 0.002, 1e-8) << json;
  // The fit did find the exponential, first in the mode list (what modes.front() would take).
  EXPECT_NEAR(field(json, "angular_frequency"), 0.0, 1e-12) << json;
  EXPECT_NEAR(field(json, "damping_rate"), 0.05, 1e-6) << json;
}

TEST(BreathingReport, ReportsTheErrorAgainstTheLowestBranchToo) {
  // A shell ringing near its thickness mode (B23 branch 2 = 1.4226 for R = 20, h = 6,
  // E = 67.5, rho_s = 11.25): matched to branch 1 (0-based), but 6x off the lowest branch.
  proto::Scenario scene;
  scene.mutable_shell()->set_middle_radius(20);
  scene.mutable_shell()->set_thickness(6);
  scene.mutable_shell()->set_young_modulus(67.5);
  scene.mutable_shell()->set_density(11.25);
  scene.mutable_shell()->set_initial_radial_strain(0.01);
  const std::vector<double> t = steps(200);
  std::vector<double> u(t.size());
  for (std::size_t i = 0; i < t.size(); ++i) u[i] = 0.2 * std::cos(1.4 * t[i]);
  JsonObject summary;
  add_breathing_report(scene, t, u, summary);
  const std::string json = summary.dump();
  const double lowest = field(json, "frequency_analytic");
  EXPECT_NEAR(lowest, 0.2012048, 1e-6) << json;
  EXPECT_EQ(field(json, "frequency_analytic_branch"), 1) << json;
  EXPECT_NEAR(field(json, "frequency_measured"), 1.4, 1e-8) << json;
  EXPECT_NEAR(field(json, "relative_error_lowest_branch"), 1.4 / lowest - 1, 1e-7) << json;
  EXPECT_NEAR(field(json, "relative_error"), 1.4 / 1.4225819522568872 - 1, 1e-7) << json;
}

TEST(BreathingReport, AStartUpTransientOfLargerAmplitudeIsNotTheMeasuredFrequency) {
  // The rho_s/rho_f = 0.1 shell's record at R = 12 (docs/validation.md, "Light shells"): the
  // breathing mode (omega 0.221, gamma 0.017, amplitude 0.026) beside a start-up transient
  // (0.486, 0.21, 0.030). Reported: the breathing mode's frequency and damping against B27's
  // lowest branch (0.21611 at rho_s = 0.1), not the transient against the second (0.379).
  proto::Scenario scene;
  scene.mutable_shell()->set_middle_radius(12);
  scene.mutable_shell()->set_thickness(4);
  scene.mutable_shell()->set_young_modulus(25.0 / 16.0);
  scene.mutable_shell()->set_density(0.1);
  scene.mutable_shell()->set_initial_radial_strain(0.01);
  scene.mutable_fluid()->set_density(1.0);
  const std::vector<double> t = steps(481);
  std::vector<double> u(t.size());
  for (std::size_t i = 0; i < t.size(); ++i)
    u[i] = 0.026 * std::exp(-0.017 * t[i]) * std::cos(0.221 * t[i]) +
           0.030 * std::exp(-0.21 * t[i]) * std::cos(0.486 * t[i]);
  JsonObject summary;
  add_breathing_report(scene, t, u, summary);
  const std::string json = summary.dump();
  EXPECT_NEAR(field(json, "frequency_measured"), 0.221, 1e-6) << json;
  EXPECT_NEAR(field(json, "damping_rate_measured"), 0.017, 1e-6) << json;
  EXPECT_EQ(field(json, "frequency_analytic_branch"), 0) << json;
  EXPECT_NEAR(field(json, "relative_error"), 0.221 / 0.2161082235540317 - 1, 1e-5) << json;
}

}  // namespace
}  // namespace lbmlsm::coupler
