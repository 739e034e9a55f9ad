#pragma once
/// @file scene.hpp
/// Loading and validating scenes (proto/scenario.proto) written in protobuf text format.
///
/// A scene is a file plus zero or more `--set` fragments merged over it in order. Syntax errors
/// and unknown fields are reported as `FILE:LINE:COLUMN: message`; semantic errors found by
/// validate_scene() name the field path and, where the field was written in the file or a
/// fragment, its line.
#include <memory>
#include <string>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/proto/scenario.pb.h"

namespace lbmlsm {

/// An error about one scene field, e.g. {"shell", "substeps"}; code that has the LoadedScene
/// prefixes the message with the field's file and line (LoadedScene::located()).
class SceneFieldError : public Error {
 public:
  SceneFieldError(std::vector<std::string> path, const std::string& message)
      : Error(message), path_(std::move(path)) {}
  const std::vector<std::string>& path() const { return path_; }

 private:
  std::vector<std::string> path_;
};

/// A parsed scene together with where each field was written.
class LoadedScene {
 public:
  LoadedScene();
  ~LoadedScene();
  LoadedScene(LoadedScene&&) noexcept;
  LoadedScene& operator=(LoadedScene&&) noexcept;

  const proto::Scenario& scenario() const { return scenario_; }
  proto::Scenario& mutable_scenario() { return scenario_; }

  /// Where the field at `path` (e.g. {"shell", "thickness"}) was last written, as
  /// "FILE:LINE" or "--set fragment 2, line 1"; "(default)" when it was never written.
  std::string location_of(const std::vector<std::string>& path) const;

  /// `error`'s message prefixed with the location of its field.
  Error located(const SceneFieldError& error) const;

 private:
  friend LoadedScene load_scene(const std::string&, const std::vector<std::string>&);
  friend LoadedScene parse_scene(const std::string&, const std::string&,
                                 const std::vector<std::string>&);
  struct Source;
  proto::Scenario scenario_;
  std::vector<std::unique_ptr<Source>> sources_;  // file first, then fragments in order
};

/// Reads `path` and merges `fragments` over it. Throws lbmlsm::Error naming file:line:column.
LoadedScene load_scene(const std::string& path, const std::vector<std::string>& fragments = {});

/// Same as load_scene() for text already in memory; `source_name` is used in messages.
LoadedScene parse_scene(const std::string& text, const std::string& source_name,
                        const std::vector<std::string>& fragments = {});

/// Schema-level checks that need no solver (positive sizes, ranges of integer fields, a shell
/// present). Physics limits (stable time steps, viscosity ranges) are checked by the solver that
/// owns the physics. Throws lbmlsm::Error naming the field and its location.
void validate_scene(const LoadedScene& scene);

/// The scene in protobuf text format (all fields that are set).
std::string scene_to_text(const proto::Scenario& scenario);

}  // namespace lbmlsm
