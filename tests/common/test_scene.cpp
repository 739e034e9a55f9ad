// Scene loading: syntax errors and typos name file:line:column and the field; --set fragments
// merge over the file; semantic errors name the field and where it was written. Every scene in
// scenarios/ is valid, and the paper scenes hold the paper's parameters.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <functional>

#include "lbmlsm/common/scene.hpp"

using lbmlsm::Error;
using lbmlsm::parse_scene;
using lbmlsm::validate_scene;

namespace {
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

const char* kScene = R"(name: "t"
steps: 10
shell {
  middle_radius: 20
  thickness: 6
}
)";
}  // namespace

TEST(Scene, ParsesAndMergesFragments) {
  auto scene = parse_scene(kScene, "t.textproto", {"shell { young_modulus: 6.25 }", "steps: 7"});
  EXPECT_EQ(scene.scenario().steps(), 7);
  EXPECT_DOUBLE_EQ(scene.scenario().shell().young_modulus(), 6.25);
  EXPECT_DOUBLE_EQ(scene.scenario().shell().middle_radius(), 20.0);  // kept from the file
  EXPECT_DOUBLE_EQ(scene.scenario().shell().density(), 11.25);       // schema default
  EXPECT_FALSE(scene.scenario().has_fluid());
  EXPECT_NO_THROW(validate_scene(scene));
}

TEST(Scene, TypoNamesFileLineColumnAndField) {
  const std::string text = "name: \"t\"\nshell {\n  middle_radus: 20\n}\n";
  const std::string message = error_of([&] { parse_scene(text, "typo.textproto"); });
  EXPECT_NE(message.find("typo.textproto:3:"), std::string::npos) << message;
  EXPECT_NE(message.find("middle_radus"), std::string::npos) << message;
}

TEST(Scene, SyntaxErrorInFragmentNamesTheFragment) {
  const std::string message =
      error_of([&] { parse_scene(kScene, "t.textproto", {"shell { thickness: }"}); });
  EXPECT_NE(message.find("--set fragment 1"), std::string::npos) << message;
}

TEST(Scene, WrongTypeIsRefused) {
  const std::string message =
      error_of([&] { parse_scene("steps: \"many\"\n", "t.textproto"); });
  EXPECT_NE(message.find("t.textproto:1:"), std::string::npos) << message;
}

TEST(Scene, SemanticErrorNamesFieldAndLine) {
  auto scene = parse_scene(kScene, "t.textproto", {});
  scene.mutable_scenario().mutable_shell()->set_thickness(50);  // h > 2R
  const std::string message = error_of([&] { validate_scene(scene); });
  EXPECT_NE(message.find("t.textproto:5"), std::string::npos) << message;
  EXPECT_NE(message.find("shell.thickness = 50"), std::string::npos) << message;

  auto fragment = parse_scene(kScene, "t.textproto", {"shell { middle_radius: -1 }"});
  const std::string m2 = error_of([&] { validate_scene(fragment); });
  EXPECT_NE(m2.find("--set fragment 1"), std::string::npos) << m2;
  EXPECT_NE(m2.find("shell.middle_radius = -1"), std::string::npos) << m2;
}

TEST(Scene, MissingShellIsRefused) {
  auto scene = parse_scene("name: \"x\"\nsteps: 3\n", "noshell.textproto", {});
  const std::string message = error_of([&] { validate_scene(scene); });
  EXPECT_NE(message.find("no 'shell"), std::string::npos) << message;
}

TEST(Scene, MissingFileIsNamed) {
  const std::string message = error_of([&] { lbmlsm::load_scene("/nonexistent/x.textproto"); });
  EXPECT_NE(message.find("/nonexistent/x.textproto"), std::string::npos) << message;
}

namespace {
// Every scene file under scenarios/, found by listing the directory (a new scene is validated
// without editing this test).
std::vector<std::filesystem::path> repository_scenes() {
  std::vector<std::filesystem::path> paths;
  for (const auto& entry : std::filesystem::directory_iterator(LBMLSM_SCENARIO_DIR))
    if (entry.path().extension() == ".textproto") paths.push_back(entry.path());
  std::sort(paths.begin(), paths.end());
  return paths;
}

lbmlsm::proto::Scenario repository_scene(const std::string& name) {
  return lbmlsm::load_scene(std::string(LBMLSM_SCENARIO_DIR) + "/" + name).scenario();
}

// c_s = sqrt(6E / 5 rho_s) for this network (nu = 1/4, paper Sec. III A) and c_f = 1/sqrt(3):
// written out here, not taken from the solver.
double sound_speed_ratio(const lbmlsm::proto::Shell& shell) {
  return std::sqrt(6.0 * shell.young_modulus() / (5.0 * shell.density())) * std::sqrt(3.0);
}

// The scenes write 1/6 and 1/9 with 16 significant digits: the parsed double is within one ulp
// (2.8e-17 for 1/6, 1.4e-17 for 1/9) of the exact fraction; 1e-16 is about 4 ulps.
constexpr double kSixteenDigits = 1e-16;
}  // namespace

TEST(Scene, RepositoryScenesAreValid) {
  const auto paths = repository_scenes();
  // The four scenes of docs/scenarios.md must be among them (a renamed or deleted scene fails).
  std::vector<std::string> names;
  for (const auto& path : paths) names.push_back(path.filename().string());
  for (const char* expected : {"breathing_filled.textproto", "breathing_vacuo.textproto",
                               "prescribed_oscillation.textproto", "rigid_cavity.textproto"})
    EXPECT_NE(std::find(names.begin(), names.end(), expected), names.end()) << expected;
  for (const auto& path : paths) {
    SCOPED_TRACE(path.string());
    lbmlsm::LoadedScene scene;
    ASSERT_NO_THROW(scene = lbmlsm::load_scene(path.string()));
    EXPECT_NO_THROW(validate_scene(scene));
    // The scene's name (reported in summary.json) is its file name.
    EXPECT_EQ(scene.scenario().name(), path.stem().string());
    // Every field was written in the file (a default would hide what the scene runs).
    EXPECT_TRUE(scene.scenario().has_steps());
    EXPECT_TRUE(scene.scenario().shell().has_middle_radius());
    EXPECT_TRUE(scene.scenario().shell().has_thickness());
  }
}

// Paper Sec. III A, Fig. 3: R = 50, h = 10, E = 67.5, rho_s = 11.25, no fluid; the shell starts
// expanded by eps = 0.01 (docs/scenarios.md) and at rest.
TEST(Scene, BreathingVacuoIsThePaperScene) {
  const auto s = repository_scene("breathing_vacuo.textproto");
  EXPECT_EQ(s.steps(), 2000);
  EXPECT_EQ(s.shell().middle_radius(), 50.0);
  EXPECT_EQ(s.shell().thickness(), 10.0);
  EXPECT_EQ(s.shell().young_modulus(), 67.5);
  EXPECT_EQ(s.shell().density(), 11.25);
  EXPECT_EQ(s.shell().initial_radial_strain(), 0.01);
  EXPECT_EQ(s.shell().center().x(), 0.0);
  EXPECT_EQ(s.shell().center().y(), 0.0);
  EXPECT_EQ(s.shell().center().z(), 0.0);
  EXPECT_EQ(s.shell().initial_velocity().x(), 0.0);
  EXPECT_EQ(s.shell().initial_velocity().y(), 0.0);
  EXPECT_EQ(s.shell().initial_velocity().z(), 0.0);
  EXPECT_EQ(s.shell().substeps(), 0);  // chosen from the stable time step
  EXPECT_EQ(s.shell().model(), lbmlsm::proto::LATTICE_SPRING);
  EXPECT_FALSE(s.has_fluid());
  EXPECT_FALSE(s.has_wall());
  EXPECT_EQ(s.output().observables_every(), 1);
}

// Paper Sec. III A, Figs. 4-6: E = 25/16, rho_s = 11.25 (c_s/c_f = 1/sqrt(2)), rho_f = 1,
// R = 50, h = 10, eta = 1/6, eta_B = 1/9, D = 5 (Sec. II C).
TEST(Scene, BreathingFilledIsThePaperScene) {
  const auto s = repository_scene("breathing_filled.textproto");
  EXPECT_EQ(s.steps(), 2000);
  EXPECT_EQ(s.shell().middle_radius(), 50.0);
  EXPECT_EQ(s.shell().thickness(), 10.0);
  EXPECT_EQ(s.shell().young_modulus(), 25.0 / 16.0);  // exact in binary
  EXPECT_EQ(s.shell().density(), 11.25);
  EXPECT_EQ(s.shell().initial_radial_strain(), 0.01);
  EXPECT_EQ(s.shell().model(), lbmlsm::proto::LATTICE_SPRING);
  EXPECT_NEAR(sound_speed_ratio(s.shell()), 1.0 / std::sqrt(2.0), 1e-15);  // round-off: 2 ulps
  ASSERT_TRUE(s.has_fluid());
  EXPECT_EQ(s.fluid().density(), 1.0);
  EXPECT_NEAR(s.fluid().shear_viscosity(), 1.0 / 6.0, kSixteenDigits);
  EXPECT_NEAR(s.fluid().bulk_viscosity(), 1.0 / 9.0, kSixteenDigits);
  EXPECT_EQ(s.fluid().initial_density_perturbation(), 0.0);
  EXPECT_EQ(s.coupling().cutoff(), 5.0);
  EXPECT_FALSE(s.has_wall());
  EXPECT_EQ(s.output().observables_every(), 1);
}

// Eq. (B30): fluid in a shell held at rest (R = 50, h = 10), low viscosities, delta = 1e-3.
TEST(Scene, RigidCavityIsWhatItsCommentSays) {
  const auto s = repository_scene("rigid_cavity.textproto");
  EXPECT_EQ(s.steps(), 3000);
  EXPECT_EQ(s.shell().middle_radius(), 50.0);
  EXPECT_EQ(s.shell().thickness(), 10.0);
  EXPECT_EQ(s.shell().model(), lbmlsm::proto::PRESCRIBED);
  EXPECT_EQ(s.shell().prescribed().kind(), lbmlsm::proto::PrescribedMotion::REST);
  ASSERT_TRUE(s.has_fluid());
  EXPECT_EQ(s.fluid().density(), 1.0);
  EXPECT_EQ(s.fluid().shear_viscosity(), 0.02);
  EXPECT_EQ(s.fluid().bulk_viscosity(), 0.02);
  EXPECT_EQ(s.fluid().initial_density_perturbation(), 1e-3);
  EXPECT_EQ(s.coupling().cutoff(), 5.0);
}

// A rigid shell (R = 20, h = 6) oscillating radially: s(t) = 1 + 0.02 sin(0.05 t).
TEST(Scene, PrescribedOscillationIsWhatItsCommentSays) {
  const auto s = repository_scene("prescribed_oscillation.textproto");
  EXPECT_EQ(s.steps(), 1000);
  EXPECT_EQ(s.shell().middle_radius(), 20.0);
  EXPECT_EQ(s.shell().thickness(), 6.0);
  EXPECT_EQ(s.shell().model(), lbmlsm::proto::PRESCRIBED);
  EXPECT_EQ(s.shell().prescribed().kind(), lbmlsm::proto::PrescribedMotion::RADIAL_OSCILLATION);
  EXPECT_EQ(s.shell().prescribed().amplitude(), 0.02);
  EXPECT_EQ(s.shell().prescribed().angular_frequency(), 0.05);
  ASSERT_TRUE(s.has_fluid());
  EXPECT_EQ(s.fluid().density(), 1.0);
  // Written to 7 digits (0.1666667, 0.1111111): 1/6 and 1/9 to 5e-8.
  EXPECT_NEAR(s.fluid().shear_viscosity(), 1.0 / 6.0, 5e-8);
  EXPECT_NEAR(s.fluid().bulk_viscosity(), 1.0 / 9.0, 5e-8);
}

// ---- did you mean -----------------------------------------------------------------------------

// An unknown field names the line and the nearest field of that message (from its descriptor):
// "densty" is one edit from "density" of Shell, "middle_radus" one from "middle_radius".
TEST(Scene, UnknownFieldSuggestsTheNearestFieldName) {
  const std::string text = "name: \"t\"\nshell {\n  middle_radius: 20\n  densty: 3\n}\n";
  const std::string message = error_of([&] { parse_scene(text, "typo.textproto"); });
  EXPECT_NE(message.find("typo.textproto:4:"), std::string::npos) << message;
  EXPECT_NE(message.find("did you mean `density`?"), std::string::npos) << message;
  // The field list is that of the message being parsed: in fluid {}, "viscosity" -> nearest
  // is a Fluid field, not a Shell one.
  const std::string m2 = error_of([&] { parse_scene(kScene, "t.textproto", {"fluid { sheer_viscosity: 1 }"}); });
  EXPECT_NE(m2.find("did you mean `shear_viscosity`?"), std::string::npos) << m2;
  EXPECT_NE(m2.find("--set fragment 1"), std::string::npos) << m2;
  // A top-level typo.
  const std::string m3 = error_of([&] { parse_scene("stpes: 4\n", "t.textproto"); });
  EXPECT_NE(m3.find("did you mean `steps`?"), std::string::npos) << m3;
  // Nothing near: no suggestion (a wrong suggestion is worse than none).
  const std::string m4 = error_of([&] { parse_scene("shell { colour: 3 }\n", "t.textproto"); });
  EXPECT_NE(m4.find("colour"), std::string::npos) << m4;
  EXPECT_EQ(m4.find("did you mean"), std::string::npos) << m4;
}

TEST(Scene, UnknownEnumValueSuggestsTheNearestValue) {
  const std::string message =
      error_of([&] { parse_scene("shell { model: PRESCRIBD }\n", "t.textproto"); });
  EXPECT_NE(message.find("t.textproto:1:"), std::string::npos) << message;
  EXPECT_NE(message.find("did you mean `PRESCRIBED`?"), std::string::npos) << message;
}

// ---- range checks -----------------------------------------------------------------------------

namespace {
// The message of validate_scene() for kScene with `fragment` merged over it.
std::string refusal(const std::string& fragment, const char* base = kScene) {
  return error_of([&] { validate_scene(parse_scene(base, "t.textproto", {fragment})); });
}

const char* kFilled = R"(name: "f"
steps: 10
shell { middle_radius: 8 thickness: 3 }
fluid { density: 1 }
)";

struct BadInput {
  const char* fragment;
  const char* base;
  std::vector<std::string> expected;  // substrings of the message: field = value, range, why
};
}  // namespace

// Each bad-input row of docs/scenarios.md ("Allowed ranges") is refused naming the field path,
// the value, the allowed range and the reason, located in the fragment that wrote it.
TEST(Scene, OutOfRangeFieldsAreRefusedWithRangeAndReason) {
  const std::vector<BadInput> cases = {
      {"steps: 0", kScene, {"steps = 0", "range [1, 1e9]"}},
      {"shell { center { y: nan } }", kScene, {"shell.center.y = nan", "finite"}},
      {"shell { middle_radius: 0 }", kScene, {"shell.middle_radius = 0", "range (0, inf)"}},
      {"shell { middle_radius: 1e8 }", kScene, {"shell.middle_radius = 100000000", "2^31"}},
      {"shell { thickness: 41 }", kScene, {"shell.thickness = 41", "0 < h < 2R = 40"}},
      {"shell { young_modulus: -1 }", kScene, {"shell.young_modulus = -1", "spring constant"}},
      {"shell { young_modulus: inf }", kScene, {"shell.young_modulus = inf", "finite"}},
      {"shell { density: 0 }", kScene, {"shell.density = 0", "node mass"}},
      {"shell { initial_radial_strain: 0.6 }", kScene,
       {"shell.initial_radial_strain = 0.6", "(-0.5, 0.5)", "spring-strain guard"}},
      {"shell { initial_velocity { x: 0.3 } }", kFilled,
       {"shell.initial_velocity = |v| = 0.3", "Mach", "0.519"}},
      {"shell { substeps: -1 }", kScene, {"shell.substeps = -1", "range [0, 100000]"}},
      {"shell { model: PRESCRIBED prescribed { kind: TRANSLATION velocity { x: 0.25 } } }", kFilled,
       {"shell.prescribed.velocity = |v| = 0.25", "Mach"}},
      {"shell { model: PRESCRIBED prescribed { kind: RADIAL_OSCILLATION amplitude: 0.1 "
       "angular_frequency: 0.3 } }",
       kFilled, {"shell.prescribed.angular_frequency = 0.3", "peak wall speed", "Mach"}},
      {"shell { model: PRESCRIBED prescribed { kind: RADIAL_OSCILLATION amplitude: 1 } }", kScene,
       {"shell.prescribed.amplitude = 1", "(-0.5, 0.5)"}},
      {"output { observables_every: 0 }", kScene, {"output.observables_every = 0", "[1, 2^31)"}},
      {"output { fields_every: -1 }", kScene, {"output.fields_every = -1"}},
      {"output { checkpoint_every: -2 }", kScene, {"output.checkpoint_every = -2"}},
      {"output { progress_every_seconds: -1 }", kScene, {"output.progress_every_seconds = -1"}},
      {"coupling { cutoff: 0.8 }", kScene,
       {"coupling.cutoff = 0.8", "[sqrt(3)/2 = 0.8660254038, inf)", "empty set"}},
      {"coupling { implicit { } }", kScene, {"coupling.implicit = present", "only with a fluid block"}},
      {"coupling { implicit { max_iterations: 0 } }", kFilled,
       {"coupling.implicit.max_iterations = 0", "range [1, 1000]", "explicit scheme"}},
      {"coupling { implicit { tolerance: 1e-13 } }", kFilled,
       {"coupling.implicit.tolerance = 1e-13", "range [1e-12, 1)", "relative residual"}},
      {"coupling { implicit { tolerance: 1 } }", kFilled, {"coupling.implicit.tolerance = 1", "range [1e-12, 1)"}},
      {"coupling { implicit { initial_relaxation: 0 } }", kFilled,
       {"coupling.implicit.initial_relaxation = 0", "range (0, 1]", "under-relaxation"}},
      {"coupling { implicit { initial_relaxation: 1.5 } }", kFilled,
       {"coupling.implicit.initial_relaxation = 1.5", "range (0, 1]"}},
      {"coupling { implicit { reuse: -1 } }", kFilled, {"coupling.implicit.reuse = -1", "range [0, 100]"}},
      {"coupling { implicit { acceleration: AITKEN reuse: 2 } }", kFilled,
       {"coupling.implicit.reuse = 2", "0 with acceleration: AITKEN", "Aitken keeps only"}},
      {"fluid { density: 0 }", kFilled, {"fluid.density = 0", "range (0, inf)"}},
      {"fluid { shear_viscosity: 0 }", kFilled,
       {"fluid.shear_viscosity = 0", "allowed shear_viscosity range (0, inf)", "Eq. (7)"}},
      {"fluid { bulk_viscosity: -1 }", kFilled, {"fluid.bulk_viscosity = -1", "Eq. (7)"}},
      {"fluid { initial_density_perturbation: 1 }", kFilled,
       {"fluid.initial_density_perturbation = 1", "range (-1, 1)", "positive"}},
      {"fluid { initial_velocity { z: -0.25 } }", kFilled,
       {"fluid.initial_velocity = |v| = 0.25", "Mach 0.4"}},
      {"fluid { padding: 0 }", kFilled, {"fluid.padding = 0", "range [1, 100000]"}},
      {"fluid { padding: 2000 }", kFilled, {"fluid.padding = 2000", "2^31"}},
      {"fluid { box { nx: 2 ny: 30 nz: 30 } }", kFilled, {"fluid.box.nx = 2", "range [3, 2^31)"}},
      {"fluid { box { nx: 2000 ny: 2000 nz: 2000 } }", kFilled, {"fluid.box = 2000 x 2000 x 2000", "32-bit"}},
      // R = 8, h = 3: a = 9.5; the box spans [-10, 10] along x, the shell needs [-10.5, 10.5].
      {"fluid { box { origin { x: -10 y: -15 z: -15 } nx: 21 ny: 30 nz: 30 } }", kFilled,
       {"fluid.box = origin.x + [0, nx - 1] = [-10, 10]", "[-10.5, 10.5] along x",
        "does not fit in the fluid box along x", "periodic image"}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.fragment);
    const std::string message = refusal(c.fragment, c.base);
    EXPECT_NE(message.find("--set fragment 1"), std::string::npos) << message;
    for (const auto& e : c.expected) EXPECT_NE(message.find(e), std::string::npos) << e << " in: " << message;
  }
}

// The edges of the ranges are accepted: a test that only refuses could pass with a check that
// refuses everything.
TEST(Scene, RangeEdgesAreAccepted) {
  for (const char* fragment : {
           "coupling { cutoff: 0.8660254037844387 }",  // √3/2 rounded up (the limit itself)
           "coupling { implicit { max_iterations: 1 tolerance: 1e-12 initial_relaxation: 1 } }",
           "coupling { implicit { max_iterations: 1000 tolerance: 0.999 reuse: 100 } }",
           "shell { initial_radial_strain: -0.49 }",
           "fluid { initial_velocity { x: 0.23 } }",  // Ma = 0.398 < 0.4
           "fluid { box { origin { x: -11 y: -11 z: -11 } nx: 23 ny: 23 nz: 23 } }",  // [-11, 11] ⊃ [-10.5, 10.5]
           "shell { model: PRESCRIBED prescribed { kind: RADIAL_OSCILLATION amplitude: 0.1 "
           "angular_frequency: 0.2 } }",  // peak wall speed 0.1 · 0.2 · 9.5 = 0.19 < 0.231
           // Fields of another mode are kept, not refused (a fragment cannot unset them).
           "shell { model: PRESCRIBED prescribed { kind: TRANSLATION velocity { x: 0.01 } "
           "amplitude: 0.02 angular_frequency: 0.05 } }",
       }) {
    SCOPED_TRACE(fragment);
    EXPECT_NO_THROW(validate_scene(parse_scene(kFilled, "t.textproto", {fragment})));
  }
}
