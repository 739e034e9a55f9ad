#include "lbmlsm/common/scene.hpp"

#include <google/protobuf/io/tokenizer.h>
#include <google/protobuf/text_format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/common/stability_limits.hpp"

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

/// Levenshtein distance (insertions, deletions, substitutions; case-sensitive).
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

/// The candidate nearest to `word`, or "" when none is close enough to be a typo of it (at
/// most max(2, |word|/3) edits: "densty" -> "density", but "colour" suggests nothing).
std::string nearest(const std::string& word, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_distance = std::max<std::size_t>(2, word.size() / 3) + 1;
  for (const auto& c : candidates) {
    const std::size_t d = edit_distance(word, c);
    if (d < best_distance) best_distance = d, best = c;
  }
  return best;
}

/// The text between the first pair of double quotes after `key` in `message`, or "".
std::string quoted_after(const std::string& message, const std::string& key) {
  const std::size_t at = message.find(key);
  if (at == std::string::npos) return "";
  const std::size_t open = message.find('"', at + key.size() - 1);
  const std::size_t close = open == std::string::npos ? open : message.find('"', open + 1);
  return close == std::string::npos ? "" : message.substr(open + 1, close - open - 1);
}

/// For the text-format parser's unknown-field and unknown-enum-value errors: "; did you mean
/// `NAME`?" with the nearest field of that message type (from its descriptor) or the nearest
/// value of that enum. "" for other errors or when nothing is near.
std::string suggestion(const std::string& message) {
  std::vector<std::string> candidates;
  std::string word;
  // 'Message type "lbmlsm.proto.Shell" has no field named "middle_radus".'
  const std::string type = quoted_after(message, "Message type \"");
  if (!type.empty() && message.find("has no field named") != std::string::npos) {
    word = quoted_after(message, "has no field named \"");
    const pb::Descriptor* d = pb::DescriptorPool::generated_pool()->FindMessageTypeByName(type);
    for (int i = 0; d != nullptr && i < d->field_count(); ++i) candidates.push_back(d->field(i)->name());
  }
  // 'Unknown enumeration value of "HRAD" for field "kind".' (the field of the message being
  // parsed is not named with its type, so every enum of the scene schema is searched.)
  if (message.find("Unknown enumeration value of") != std::string::npos) {
    word = quoted_after(message, "Unknown enumeration value of \"");
    const pb::FileDescriptor* file = proto::Scenario::descriptor()->file();
    std::vector<const pb::EnumDescriptor*> enums;
    for (int i = 0; i < file->enum_type_count(); ++i) enums.push_back(file->enum_type(i));
    for (int m = 0; m < file->message_type_count(); ++m)
      for (int i = 0; i < file->message_type(m)->enum_type_count(); ++i)
        enums.push_back(file->message_type(m)->enum_type(i));
    for (const auto* e : enums)
      for (int i = 0; i < e->value_count(); ++i) candidates.push_back(e->value(i)->name());
  }
  if (word.empty()) return "";
  const std::string best = nearest(word, candidates);
  return best.empty() ? "" : "; did you mean `" + best + "`?";
}

/// Collects parser errors as "NAME:LINE:COLUMN: message" (protobuf counts from 0), with a
/// suggestion for a misspelt field or enum value.
class SceneErrorCollector : public pb::io::ErrorCollector {
 public:
  explicit SceneErrorCollector(std::string name) : name_(std::move(name)) {}
  void AddError(int line, pb::io::ColumnNumber column, const std::string& message) override {
    std::ostringstream s;
    const std::string hint = suggestion(message);
    // "... no field named "densty"; did you mean `density`?" (the parser's full stop dropped).
    const bool drop_stop = !hint.empty() && !message.empty() && message.back() == '.';
    s << name_ << ":" << line + 1 << ":" << column + 1 << ": "
      << (drop_stop ? message.substr(0, message.size() - 1) : message) << hint;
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

std::string str(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

}  // namespace

namespace {

// Largest node count the 32-bit node indices of the fluid coupling (ShellCoupling) and the
// solid's int32 neighbour lists can address: beyond it the solvers cannot run the scene at all.
constexpr double kMaxIndexableNodes = 2147483647.0;
constexpr double kHalfDiagonal = 0.86602540378443865;  // √3/2: the solid-coverage radius (Fig. 1)
constexpr double kHalfFaceDiagonal = 0.70710678118654752;  // √2/2: half the longest D3Q19 link
constexpr std::int64_t kMaxSteps = 1000000000;
constexpr int kMaxSubsteps = 100000;
// Implicit coupling: a step of 1000 iterations costs as much as 1000 explicit steps; 100 past
// steps of IQN-ILS columns are 2 x 100 x max_iterations vectors of 3n doubles.
constexpr int kMaxImplicitIterations = 1000;
constexpr int kMaxImplicitReuse = 100;
constexpr double kMinImplicitTolerance = 1e-12;

/// Range checks of one scene, each naming the field path, its value, the allowed range and the
/// physical reason (docs/scenarios.md, "Allowed ranges").
class SceneChecker {
 public:
  explicit SceneChecker(const LoadedScene& scene) : scene_(scene) {}

  void require(bool ok, const std::vector<std::string>& path, const std::string& value,
               const std::string& allowed, const std::string& why) const {
    LBMLSM_CHECK(ok, scene_.location_of(path) << ": " << join_path(path) << " = " << value
                                              << ": allowed " << allowed << "; " << why);
  }
  void positive(double v, const std::vector<std::string>& path, const std::string& why) const {
    require(std::isfinite(v) && v > 0, path, str(v), "range (0, inf), finite", why);
  }
  void finite_vec3(const proto::Vec3& v, std::vector<std::string> path) const {
    path.emplace_back();
    for (const char* c : {"x", "y", "z"}) {
      path.back() = c;
      const double value = c[0] == 'x' ? v.x() : c[0] == 'y' ? v.y() : v.z();
      require(std::isfinite(value), path, str(value), "any finite number",
              "a NaN or Inf position or velocity makes every later value NaN");
    }
  }

 private:
  const LoadedScene& scene_;
};

double norm(const proto::Vec3& v) { return std::sqrt(v.x() * v.x() + v.y() * v.y() + v.z() * v.z()); }

/// A velocity the fluid meets at t = 0 (uniform initial flow, wall speed of a prescribed motion)
/// must be below the Mach number at which the fluid guard stops the run.
void check_mach(const SceneChecker& check, double speed, const std::vector<std::string>& path,
                const std::string& value, const std::string& what) {
  const double limit = limits::kMachStop * limits::kFluidSoundSpeed;
  check.require(std::isfinite(speed) && speed < limit, path, value,
                "|v| < " + str(limits::kMachStop) + " c_f = " + str(limit),
                what + " is " + str(speed / limits::kFluidSoundSpeed) +
                    " in Mach (|v|/c_f, c_f = 1/sqrt(3)); above Mach " + str(limits::kMachStop) +
                    " the second-order equilibrium (Eq. 4) is no longer a Navier-Stokes fluid "
                    "and the fluid guard would stop the run (docs/stability.md)");
}

void check_shell(const SceneChecker& check, const proto::Scenario& s) {
  const proto::Shell& shell = s.shell();
  check.finite_vec3(shell.center(), {"shell", "center"});
  check.positive(shell.middle_radius(), {"shell", "middle_radius"},
                 "R = (a + b)/2 is the radius of the shell's mid-surface");
  const double R = shell.middle_radius(), h = shell.thickness();
  check.require(std::isfinite(h) && h > 0 && h < 2 * R, {"shell", "thickness"}, str(h),
                "range 0 < h < 2R = " + str(2 * R),
                "the inner radius b = R - h/2 must be positive and the outer a = R + h/2 larger");
  // 4πRh(1 + h²/12R²) lattice nodes (docs/scenarios.md, node selection rule).
  const double nodes = 4.0 * M_PI * R * h * (1.0 + h * h / (12.0 * R * R));
  check.require(nodes < kMaxIndexableNodes, {"shell", "middle_radius"}, str(R),
                "4 pi R h (1 + h^2/12R^2) < 2^31 LSM nodes",
                "the shell would have " + str(nodes) +
                    " nodes, more than the solvers' 32-bit node indices address");
  check.positive(shell.young_modulus(), {"shell", "young_modulus"},
                 "E = 5k/2 gives the spring constant k (Eq. 8); k <= 0 is no elastic solid");
  check.positive(shell.density(), {"shell", "density"},
                 "rho_s = M/dx^3 is the node mass M of Eq. (11), which divides the force");
  const double eps = shell.initial_radial_strain();
  check.require(std::isfinite(eps) && std::abs(eps) < limits::kSpringStrainStop,
                {"shell", "initial_radial_strain"}, str(eps),
                "range (-" + str(limits::kSpringStrainStop) + ", " + str(limits::kSpringStrainStop) + ")",
                "a radial strain eps stretches every spring by eps; the spring-strain guard stops "
                "a run at |l - l0|/l0 = " + str(limits::kSpringStrainStop) +
                    " (the spring network is a small-strain model, docs/stability.md)");
  check.finite_vec3(shell.initial_velocity(), {"shell", "initial_velocity"});
  if (s.has_fluid())
    check_mach(check, norm(shell.initial_velocity()), {"shell", "initial_velocity"},
               "|v| = " + str(norm(shell.initial_velocity())),
               s.fluid().has_initial_velocity()
                   ? "the initial wall speed"
                   : "the initial flow (the fluid takes the shell's velocity when "
                     "fluid.initial_velocity is not set)");
  check.require(shell.substeps() >= 0 && shell.substeps() <= kMaxSubsteps, {"shell", "substeps"},
                std::to_string(shell.substeps()), "range [0, " + std::to_string(kMaxSubsteps) + "]",
                "0 = chosen from the stable time step; an explicit count below the stable one is "
                "refused by solid_solver with the smallest stable count, a larger one only costs "
                "time");
  // (Fields of another mode — shell.prescribed with the spring model, the amplitude with a
  // translation — are not refused: a --set fragment that switches the mode cannot unset what
  // the file wrote. docs/scenarios.md says which mode uses which field.)
  if (shell.model() != proto::PRESCRIBED) return;
  const proto::PrescribedMotion& p = shell.prescribed();
  const double a = R + 0.5 * h;
  check.finite_vec3(p.velocity(), {"shell", "prescribed", "velocity"});
  check.require(std::isfinite(p.amplitude()) && std::abs(p.amplitude()) < limits::kSpringStrainStop,
                {"shell", "prescribed", "amplitude"}, str(p.amplitude()),
                "range (-" + str(limits::kSpringStrainStop) + ", " + str(limits::kSpringStrainStop) + ")",
                "s(t) = 1 + amplitude sin(w t) must stay positive with margin (at |amplitude| >= 1 "
                "the shell passes through its centre)");
  check.require(std::isfinite(p.angular_frequency()) && p.angular_frequency() >= 0,
                {"shell", "prescribed", "angular_frequency"}, str(p.angular_frequency()),
                "range [0, inf), finite", "a negative frequency is the same motion with -amplitude");
  if (s.has_fluid()) {
    if (p.kind() == proto::PrescribedMotion::TRANSLATION)
      check_mach(check, norm(p.velocity()), {"shell", "prescribed", "velocity"},
                 "|v| = " + str(norm(p.velocity())), "the wall speed");
    if (p.kind() == proto::PrescribedMotion::RADIAL_OSCILLATION)
      check_mach(check, std::abs(p.amplitude()) * p.angular_frequency() * a,
                 {"shell", "prescribed", "angular_frequency"}, str(p.angular_frequency()),
                 "the peak wall speed |amplitude| w a");
  }
}

void check_fluid(const SceneChecker& check, const proto::Scenario& s) {
  const proto::Fluid& f = s.fluid();
  const proto::Shell& shell = s.shell();
  check.positive(f.density(), {"fluid", "density"},
                 "rho_0 is the reference density of Eqs. (12) and (15) and the initial density");
  // Eq. (7): λ = −2/(1 + 6η/ρ) and λ_B = −2/(1 + 9η_B/ρ) lie in (−2, 0) exactly when the
  // viscosities are positive (τ > 1/2 in BGK terms).
  check.require(std::isfinite(f.shear_viscosity()) && f.shear_viscosity() > 0,
                {"fluid", "shear_viscosity"}, str(f.shear_viscosity()),
                "shear_viscosity range (0, inf)",
                "Eq. (7) then gives lambda = -2/(1 + 6 eta/rho) in (-2, 0), the stable range of "
                "Eq. (5)");
  check.require(std::isfinite(f.bulk_viscosity()) && f.bulk_viscosity() > 0,
                {"fluid", "bulk_viscosity"}, str(f.bulk_viscosity()), "bulk_viscosity range (0, inf)",
                "Eq. (7) then gives lambda_B = -2/(1 + 9 eta_B/rho) in (-2, 0), the stable range "
                "of Eq. (5)");
  const double delta = f.initial_density_perturbation();
  check.require(std::isfinite(delta) && std::abs(delta) < 1, {"fluid", "initial_density_perturbation"},
                str(delta), "range (-1, 1)",
                "rho = rho_0 (1 + delta j0(k r)) with |j0| <= 1 must stay positive");
  check.finite_vec3(f.initial_velocity(), {"fluid", "initial_velocity"});
  if (f.has_initial_velocity())
    check_mach(check, norm(f.initial_velocity()), {"fluid", "initial_velocity"},
               "|v| = " + str(norm(f.initial_velocity())), "the initial flow");
  const double a = shell.middle_radius() + 0.5 * shell.thickness();
  if (!f.has_box()) {
    check.require(f.padding() >= 1 && f.padding() <= 100000, {"fluid", "padding"},
                  std::to_string(f.padding()), "range [1, 100000]",
                  "the default box must keep one vacuum node beyond the shell's solid nodes "
                  "(a + sqrt(3)/2) so that the shell does not touch its periodic image");
    const double n = 2.0 * (std::ceil(a) + f.padding()) + 2.0;
    check.require(n * n * n < kMaxIndexableNodes, {"fluid", "padding"}, std::to_string(f.padding()),
                  "a default box of fewer than 2^31 nodes",
                  "the box would have " + str(n * n * n) +
                      " nodes, more than the fluid's 32-bit node indices address");
    return;
  }
  const proto::Box& box = f.box();
  check.finite_vec3(box.origin(), {"fluid", "box", "origin"});
  const int n[3] = {box.nx(), box.ny(), box.nz()};
  const char* names[3] = {"nx", "ny", "nz"};
  double total = 1;
  for (int d = 0; d < 3; ++d) {
    check.require(n[d] >= 3, {"fluid", "box", names[d]}, std::to_string(n[d]), "range [3, 2^31)",
                  "a fluid node needs a solid and a vacuum layer around it in a periodic box");
    total *= n[d];
  }
  check.require(total < kMaxIndexableNodes, {"fluid", "box"},
                std::to_string(n[0]) + " x " + std::to_string(n[1]) + " x " + std::to_string(n[2]),
                "nx ny nz < 2^31 nodes (about " + str(kMaxIndexableNodes * 153 / 1e9) + " GB)",
                "the fluid's node indices are 32-bit; each node costs 153 bytes");
  // The shell's solid nodes reach a + √3/2 from C (Fig. 1); one more node of vacuum keeps the
  // shell from touching its periodic image. D needs no margin: Eqs. (13) and (16) are evaluated
  // only at boundary links and created nodes, which lie inside the inner radius b.
  const double c[3] = {shell.center().x(), shell.center().y(), shell.center().z()};
  const double o[3] = {box.origin().x(), box.origin().y(), box.origin().z()};
  for (int d = 0; d < 3; ++d) {
    const double low = o[d], high = o[d] + n[d] - 1;
    const char axis = "xyz"[d];
    std::ostringstream span;
    span << "[" << low << ", " << high << "]";
    check.require(c[d] - a >= low + 1 && c[d] + a <= high - 1, {"fluid", "box"},
                  std::string("origin.") + axis + " + [0, n" + axis + " - 1] = " + span.str(),
                  "a box that contains [C - a - 1, C + a + 1] = [" + str(c[d] - a - 1) + ", " +
                      str(c[d] + a + 1) + "] along " + axis,
                  std::string("the shell does not fit in the fluid box along ") + axis +
                      ": its solid nodes reach a + sqrt(3)/2 from the centre (a = R + h/2 = " +
                      str(a) + ") and one node of vacuum must separate it from its periodic image");
  }
}

/// coupling.implicit (docs/scenarios.md, `coupling`): the sub-iterations of implicit coupling.
void check_implicit_coupling(const SceneChecker& check, const proto::Scenario& s) {
  const proto::ImplicitCoupling& c = s.coupling().implicit();
  const bool iqn = c.acceleration() == proto::ImplicitCoupling::IQN_ILS;
  check.require(s.has_fluid(), {"coupling", "implicit"}, "present", "only with a fluid block",
                "the sub-iterations converge the fluid forces on the shell; without a fluid there is "
                "nothing to iterate");
  check.require(c.max_iterations() >= 1 && c.max_iterations() <= kMaxImplicitIterations,
                {"coupling", "implicit", "max_iterations"}, std::to_string(c.max_iterations()),
                "range [1, " + std::to_string(kMaxImplicitIterations) + "]",
                "each iteration costs a whole coupling step of both solvers (1 = the explicit scheme, "
                "with its residual measured)");
  check.require(std::isfinite(c.tolerance()) && c.tolerance() >= kMinImplicitTolerance && c.tolerance() < 1,
                {"coupling", "implicit", "tolerance"}, str(c.tolerance()),
                "range [" + str(kMinImplicitTolerance) + ", 1)",
                "the relative residual |F - F~|/|F| of the interface forces; below 1e-12 the round-off "
                "of the forces themselves (Eq. 16 sums over links) can keep it from being reached");
  check.require(std::isfinite(c.initial_relaxation()) && c.initial_relaxation() > 0 &&
                    c.initial_relaxation() <= 1,
                {"coupling", "implicit", "initial_relaxation"}, str(c.initial_relaxation()),
                "range (0, 1]",
                "the under-relaxation F~ + omega (F - F~) of a step's first iteration (Aitken: the cap of "
                "|omega| there); 1 is the plain fixed-point iteration");
  check.require(c.reuse() >= 0 && c.reuse() <= kMaxImplicitReuse, {"coupling", "implicit", "reuse"},
                std::to_string(c.reuse()), "range [0, " + std::to_string(kMaxImplicitReuse) + "]",
                "IQN-ILS keeps the columns of this many past steps; each column costs 2 x 3n doubles");
  check.require(iqn || c.reuse() == 0, {"coupling", "implicit", "reuse"}, std::to_string(c.reuse()),
                "0 with acceleration: AITKEN",
                "past steps' columns are IQN-ILS's; Aitken keeps only its factor omega");
}

}  // namespace

void validate_scene(const LoadedScene& scene) {
  const proto::Scenario& s = scene.scenario();
  const SceneChecker check(scene);
  check.require(s.steps() >= 1 && s.steps() <= kMaxSteps, {"steps"}, std::to_string(s.steps()),
                "range [1, 1e9]", "coupling steps to run (1e9 steps take years at paper scale)");
  LBMLSM_CHECK(s.has_shell(), scene.location_of({"name"})
                                  << ": the scene has no 'shell { ... }' block; every scene needs"
                                     " a shell (see docs/scenarios.md)");
  check_shell(check, s);

  const proto::Output& out = s.output();
  check.require(out.observables_every() >= 1, {"output", "observables_every"},
                std::to_string(out.observables_every()), "range [1, 2^31)",
                "coupling steps between observable rows (the last step is always written)");
  check.require(out.fields_every() >= 0, {"output", "fields_every"},
                std::to_string(out.fields_every()), "range [0, 2^31)", "0 = no field snapshots");
  check.require(out.checkpoint_every() >= 0, {"output", "checkpoint_every"},
                std::to_string(out.checkpoint_every()), "range [0, 2^31)", "0 = no checkpoints");
  check.require(out.progress_every_seconds() >= 0, {"output", "progress_every_seconds"},
                std::to_string(out.progress_every_seconds()), "range [0, 2^31)",
                "0 = no progress line");

  const double D = s.coupling().cutoff();
  check.require(std::isfinite(D) && D >= kHalfDiagonal, {"coupling", "cutoff"}, str(D),
                "range [sqrt(3)/2 = " + str(kHalfDiagonal) + ", inf)",
                "a boundary link ends on a SOLID node, i.e. one within sqrt(3)/2 of an LSM node "
                "(Fig. 1); with D < sqrt(3)/2 even that node's own LSM node can be beyond D of "
                "the link, so the Eq. (13) average can be over an empty set (no wall velocity, "
                "the link's force lost from Eq. 16). D >= sqrt(3)/2 + sqrt(2)/2 = " +
                    str(kHalfDiagonal + kHalfFaceDiagonal) +
                    " guarantees every link a neighbour; in between, the fluid refuses a step "
                    "with an unmapped link; the paper uses D = 5");
  if (s.has_fluid()) check_fluid(check, s);
  if (s.coupling().has_implicit()) check_implicit_coupling(check, s);
  check.require(s.has_fluid() || s.coupling().wall_velocity() == proto::Coupling::END_OF_STEP,
                {"coupling", "wall_velocity"}, proto::Coupling::WallVelocity_Name(s.coupling().wall_velocity()),
                "END_OF_STEP without a fluid block",
                "the wall velocity is what the fluid's moving bounce-back (Eqs. 12-13) reads; without a "
                "fluid nothing reads it");

  // ---- wall { ... } -----------------------------------------------------------------------------
  // Paper Eqs. (18)–(19); the wall (yz plane) lies on the −x side of the shell and pushes +x.
  if (s.has_wall()) {
    const proto::Wall& w = s.wall();
    const proto::Shell& shell = s.shell();
    const bool hard = w.kind() == proto::Wall::HARD;
    check.positive(w.sigma(), {"wall", "sigma"}, "the range of the wall force");
    check.require(std::isfinite(w.epsilon()) && (hard ? w.epsilon() > 0 : w.epsilon() >= 0),
                  {"wall", "epsilon"}, str(w.epsilon()), hard ? "range (0, inf)" : "range [0, inf)",
                  hard ? "the amplitude of Eq. 18 (1 as printed in the paper)"
                       : "the depth of the Lennard-Jones potential, Eq. 19");
    const double left = shell.center().x() - (shell.middle_radius() + 0.5 * shell.thickness());
    check.require(std::isfinite(w.position()) && w.position() < left, {"wall", "position"},
                  str(w.position()), "range (-inf, C_x - (R + h/2) = " + str(left) + ")",
                  "the wall must lie outside the shell, left of its outer surface (it acts on "
                  "nodes to its right, pushing them towards +x)");
    const double floor =
        hard ? w.position() : w.position() + std::pow(2.0, 1.0 / 6.0) * w.sigma();
    check.require(w.cutoff() > floor, {"wall", "cutoff"}, str(w.cutoff()),
                  "range (" + str(floor) + ", inf]",
                  hard ? "the hard-wall force acts below the cutoff, which must exceed "
                         "wall.position"
                       : "the cut of the attractive tail must exceed r_x,c = position + "
                         "2^(1/6) sigma (it may not cut the repulsive core); inf for no cut");
  }
}

std::string scene_to_text(const proto::Scenario& scenario) {
  std::string text;
  pb::TextFormat::PrintToString(scenario, &text);
  return text;
}

}  // namespace lbmlsm
