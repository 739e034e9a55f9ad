#include "lbmlsm/common/scene.hpp"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm {

namespace pb = google::protobuf;

struct LoadedScene::Source {
  std::string name;  // file path or "--set fragment N"
  bool is_file = false;
  pb::TextFormat::ParseInfoTree locations;
};

LoadedScene::LoadedScene() = default;
LoadedScene::~LoadedScene() = default;
LoadedScene::LoadedScene(LoadedScene&&) noexcept = default;
LoadedScene& LoadedScene::operator=(LoadedScene&&) noexcept = default;

namespace {

/// Collects parser errors as "NAME:LINE:COLUMN: message" (protobuf counts from 0).
class SceneErrorCollector : public pb::io::ErrorCollector {
 public:
  explicit SceneErrorCollector(std::string name) : name_(std::move(name)) {}
  void AddError(int line, pb::io::ColumnNumber column, const std::string& message) override {
    std::ostringstream s;
    s << name_ << ":" << line + 1 << ":" << column + 1 << ": " << message;
    errors_.push_back(s.str());
  }
  void AddWarning(int line, pb::io::ColumnNumber column, const std::string& message) override {
    AddError(line, column, "warning: " + message);
  }
  std::string joined() const {
    std::string all;
    for (const auto& e : errors_) all += (all.empty() ? "" : "\n") + e;
    return all;
  }

 private:
  std::string name_;
  std::vector<std::string> errors_;
};

void merge_text(const std::string& text, const std::string& name, pb::Message* message,
                pb::TextFormat::ParseInfoTree* tree) {
  SceneErrorCollector errors(name);
  pb::TextFormat::Parser parser;
  parser.RecordErrorsTo(&errors);
  parser.WriteLocationsTo(tree);
  LBMLSM_CHECK(parser.MergeFromString(text, message),
               "cannot parse scene:\n" << errors.joined());
}

}  // namespace

LoadedScene parse_scene(const std::string& text, const std::string& source_name,
                        const std::vector<std::string>& fragments) {
  LoadedScene scene;
  auto file = std::make_unique<LoadedScene::Source>();
  file->name = source_name;
  file->is_file = true;
  merge_text(text, source_name, &scene.scenario_, &file->locations);
  scene.sources_.push_back(std::move(file));
  for (std::size_t i = 0; i < fragments.size(); ++i) {
    auto fragment = std::make_unique<LoadedScene::Source>();
    fragment->name = "--set fragment " + std::to_string(i + 1) + " ('" + fragments[i] + "')";
    merge_text(fragments[i], fragment->name, &scene.scenario_, &fragment->locations);
    scene.sources_.push_back(std::move(fragment));
  }
  return scene;
}

LoadedScene load_scene(const std::string& path, const std::vector<std::string>& fragments) {
  std::ifstream in(path);
  LBMLSM_CHECK(in.good(), "cannot open scene file '" << path << "'");
  std::stringstream text;
  text << in.rdbuf();
  return parse_scene(text.str(), path, fragments);
}

std::string LoadedScene::location_of(const std::vector<std::string>& path) const {
  // The last source that wrote the field wins, as in the merge itself.
  for (auto it = sources_.rbegin(); it != sources_.rend(); ++it) {
    const pb::TextFormat::ParseInfoTree* tree = &(*it)->locations;
    const pb::Descriptor* descriptor = proto::Scenario::descriptor();
    bool found = true;
    pb::TextFormat::ParseLocation location;
    for (std::size_t depth = 0; depth < path.size() && found; ++depth) {
      const pb::FieldDescriptor* field = descriptor->FindFieldByName(path[depth]);
      if (field == nullptr) {
        found = false;
        break;
      }
      if (depth + 1 == path.size()) {
        location = tree->GetLocation(field, -1);
        found = location.line >= 0;
      } else {
        tree = tree->GetTreeForNested(field, -1);
        found = tree != nullptr;
        descriptor = field->message_type();
        found = found && descriptor != nullptr;
      }
    }
    if (found) {
      std::ostringstream s;
      s << (*it)->name << ":" << location.line + 1;
      return s.str();
    }
  }
  return sources_.empty() ? "(default)" : sources_.front()->name + " (default value)";
}

Error LoadedScene::located(const SceneFieldError& error) const {
  return Error(location_of(error.path()) + ": " + error.what());
}

namespace {

std::string join_path(const std::vector<std::string>& path) {
  std::string s;
  for (const auto& p : path) s += (s.empty() ? "" : ".") + p;
  return s;
}

/// Throws a located error for field `path` unless ok.
void require(const LoadedScene& scene, bool ok, const std::vector<std::string>& path,
             const std::string& value, const std::string& rule) {
  LBMLSM_CHECK(ok, scene.location_of(path) << ": " << join_path(path) << " = " << value << ": "
                                           << rule);
}

std::string str(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

}  // namespace

void validate_scene(const LoadedScene& scene) {
  const proto::Scenario& s = scene.scenario();
  require(scene, s.steps() > 0, {"steps"}, std::to_string(s.steps()), "must be > 0");
  LBMLSM_CHECK(s.has_shell(), scene.location_of({"name"})
                                  << ": the scene has no 'shell { ... }' block; every scene needs"
                                     " a shell (see docs/scenarios.md)");
  const proto::Shell& shell = s.shell();
  auto finite = [](double v) { return std::isfinite(v); };
  require(scene, finite(shell.middle_radius()) && shell.middle_radius() > 0,
          {"shell", "middle_radius"}, str(shell.middle_radius()), "must be > 0");
  require(scene,
          finite(shell.thickness()) && shell.thickness() > 0 &&
              shell.thickness() < 2 * shell.middle_radius(),
          {"shell", "thickness"}, str(shell.thickness()),
          "must satisfy 0 < h < 2R = " + str(2 * shell.middle_radius()));
  require(scene, finite(shell.young_modulus()) && shell.young_modulus() > 0,
          {"shell", "young_modulus"}, str(shell.young_modulus()), "must be > 0");
  require(scene, finite(shell.density()) && shell.density() > 0, {"shell", "density"},
          str(shell.density()), "must be > 0");
  require(scene, finite(shell.initial_radial_strain()) && std::abs(shell.initial_radial_strain()) < 0.5,
          {"shell", "initial_radial_strain"}, str(shell.initial_radial_strain()),
          "must lie in (-0.5, 0.5); the spring model is linear-elastic only for small strains");
  require(scene, shell.substeps() >= 0, {"shell", "substeps"}, std::to_string(shell.substeps()),
          "must be >= 0 (0 = chosen from the stable time step)");
  const proto::Output& out = s.output();
  require(scene, out.observables_every() >= 1, {"output", "observables_every"},
          std::to_string(out.observables_every()), "must be >= 1");
  require(scene, out.fields_every() >= 0, {"output", "fields_every"},
          std::to_string(out.fields_every()), "must be >= 0");
  require(scene, out.checkpoint_every() >= 0, {"output", "checkpoint_every"},
          std::to_string(out.checkpoint_every()), "must be >= 0");
  require(scene, s.coupling().cutoff() > 0, {"coupling", "cutoff"}, str(s.coupling().cutoff()),
          "must be > 0");
  if (s.has_fluid()) {
    require(scene, s.fluid().density() > 0, {"fluid", "density"}, str(s.fluid().density()),
            "must be > 0");
    // Eq. (7): λ = −2/(1 + 6η/ρ) and λ_B = −2/(1 + 9η_B/ρ) lie in (−2, 0) exactly when the
    // viscosities are positive (τ > 1/2 in BGK terms).
    require(scene, s.fluid().shear_viscosity() > 0, {"fluid", "shear_viscosity"},
            str(s.fluid().shear_viscosity()),
            "must be > 0: Eq. (7) then gives lambda = -2/(1 + 6 eta/rho) in (-2, 0), the stable "
            "range of Eq. (5); allowed shear_viscosity range (0, inf)");
    require(scene, s.fluid().bulk_viscosity() > 0, {"fluid", "bulk_viscosity"},
            str(s.fluid().bulk_viscosity()),
            "must be > 0: Eq. (7) then gives lambda_B = -2/(1 + 9 eta_B/rho) in (-2, 0); allowed "
            "bulk_viscosity range (0, inf)");
  }
  if (s.has_wall()) {
    // Paper Eqs. (18)–(19); the wall (yz plane) lies on the −x side of the shell and pushes +x.
    const proto::Wall& w = s.wall();
    const bool hard = w.kind() == proto::Wall::HARD;
    require(scene, finite(w.sigma()) && w.sigma() > 0, {"wall", "sigma"}, str(w.sigma()),
            "must be > 0 (the range of the wall force)");
    require(scene, finite(w.epsilon()) && (hard ? w.epsilon() > 0 : w.epsilon() >= 0),
            {"wall", "epsilon"}, str(w.epsilon()),
            hard ? "must be > 0 (the amplitude of Eq. 18; 1 as printed in the paper)"
                 : "must be >= 0 (the depth of the Lennard-Jones potential, Eq. 19)");
    const double a = shell.middle_radius() + 0.5 * shell.thickness();
    const double left = shell.center().x() - a;
    require(scene, finite(w.position()) && w.position() < left, {"wall", "position"},
            str(w.position()),
            "must lie outside the shell, left of its outer surface at C_x - (R + h/2) = " +
                str(left) + " (the wall acts on nodes to its right, pushing them towards +x)");
    const double floor = hard ? w.position() : w.position() + std::pow(2.0, 1.0 / 6.0) * w.sigma();
    require(scene, w.cutoff() > floor, {"wall", "cutoff"}, str(w.cutoff()),
            hard ? "must exceed wall.position = " + str(floor) + " (the force acts below the cutoff)"
                 : "must exceed r_x,c = position + 2^(1/6) sigma = " + str(floor) +
                       " (the cut may only remove the attractive tail; inf for no cut)");
  }
}

std::string scene_to_text(const proto::Scenario& scenario) {
  std::string text;
  pb::TextFormat::PrintToString(scenario, &text);
  return text;
}

}  // namespace lbmlsm
