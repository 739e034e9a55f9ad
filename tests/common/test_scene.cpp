// Scene loading: syntax errors and typos name file:line:column and the field; --set fragments
// merge over the file; semantic errors name the field and where it was written.
#include <gtest/gtest.h>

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

TEST(Scene, RepositoryScenesAreValid) {
  for (const char* name : {"breathing_vacuo.textproto"}) {
    const std::string path = std::string(LBMLSM_SCENARIO_DIR) + "/" + name;
    EXPECT_NO_THROW(validate_scene(lbmlsm::load_scene(path))) << path;
  }
}
