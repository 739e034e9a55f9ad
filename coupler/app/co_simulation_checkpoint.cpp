// CoSimulation: DIR/checkpoint_K.h5 (the coupler's state after step K, linked to the
// participants' files of the same step) and the restart from it (--restart; docs/output.md).
#include <filesystem>
#include <vector>

#include <google/protobuf/util/message_differencer.h>

#include "co_simulation.hpp"
#include "co_simulation_peer.hpp"
#include "lbmlsm/common/checkpoint_file.hpp"

namespace lbmlsm::coupler {

namespace {

/// A scene with the fields a restart may change (the step count, the outputs) cleared.
proto::Scenario restart_invariant(proto::Scenario scenario) {
  scenario.clear_steps();
  scenario.clear_output();
  return scenario;
}

constexpr const char* kCheckpointFormat = "lbmlsm checkpoint 1";

}  // namespace

std::string CoSimulation::participant_checkpoint(std::int64_t step, const std::string& role) const {
  return std::filesystem::absolute(std::filesystem::path(options_.output_directory) /
                                   ("checkpoint_" + std::to_string(step) + "." + role + ".h5"))
      .string();
}

void CoSimulation::write_checkpoint(std::int64_t step) {
  const std::string path = (std::filesystem::path(options_.output_directory) /
                            ("checkpoint_" + std::to_string(step) + ".h5")).string();
  CheckpointFile file(path, CheckpointFile::Mode::kCreate);
  file.set_attribute("format", kCheckpointFormat);
  file.set_attribute("step", step);
  file.set_attribute("protocol_version", static_cast<std::int64_t>(proto::PROTOCOL_VERSION_CURRENT));
  file.set_attribute("scene", scene_to_text(scene_.scenario()));
  file.write_bytes("coupler/scenario", scene_.scenario().SerializeAsString());
  file.write("coupler/forces", forces_.to_vector(), 3);
  file.write_bytes("coupler/observables_history", history_.SerializeAsString());
  // Implicit coupling: what later steps' accelerations depend on (Aitken's factor, IQN-ILS's
  // reused columns), so that the restarted run continues bit for bit.
  if (acceleration_) file.write("coupler/acceleration", acceleration_->saved_state(), 1);
  // The participants wrote their files before replying to this step; link them by relative
  // name, so that the checkpoint directory can be moved as a whole.
  const std::string solid_file = std::filesystem::path(participant_checkpoint(step, "solid")).filename();
  file.set_attribute("solid_file", solid_file);
  file.set_attribute("solid_process", solid_->process);
  file.link_external("solid", solid_file, "/solid");
  if (fluid_) {
    const std::string fluid_file = std::filesystem::path(participant_checkpoint(step, "fluid")).filename();
    file.set_attribute("fluid_file", fluid_file);
    file.set_attribute("fluid_process", fluid_->process);
    file.link_external("fluid", fluid_file, "/fluid");
  }
  file.close();
  checkpoints_.push_back(path);
}

void CoSimulation::read_restart() {
  const std::string& path = options_.restart_file;
  const CheckpointFile file(path, CheckpointFile::Mode::kRead);
  LBMLSM_CHECK(file.string_attribute("format") == kCheckpointFormat,
               "'" << path << "' is not a lbmlsm checkpoint (format '" << file.string_attribute("format")
                   << "'); restart from DIR/checkpoint_K.h5");
  restart_step_ = file.int_attribute("step");
  proto::Scenario saved;
  LBMLSM_CHECK(saved.ParseFromString(file.read_bytes("coupler/scenario")),
               "the checkpoint '" << path << "' holds an unreadable scene");
  google::protobuf::util::MessageDifferencer differ;
  std::string differences;
  differ.ReportDifferencesToString(&differences);
  LBMLSM_CHECK(differ.Compare(restart_invariant(saved), restart_invariant(scene_.scenario())),
               "the checkpoint '" << path << "' was written for another scene: only steps and output "
                                  << "may change on a restart; differences (checkpoint vs this scene):\n"
                                  << differences);
  LBMLSM_CHECK(scene_.scenario().steps() > restart_step_,
               "the scene asks for steps: " << scene_.scenario().steps() << ", but the checkpoint '"
                                            << path << "' is at step " << restart_step_
                                            << "; set steps beyond it to continue the run");
  const std::vector<double> forces = file.read_doubles("coupler/forces");
  if (acceleration_) acceleration_->restore_state(file.read_doubles("coupler/acceleration"));
  forces_ = ArrayFrame(forces.data(), forces.size());
  forces_checked_ = false;  // from a file: the solid checks the first step's forces itself
  LBMLSM_CHECK(history_.ParseFromString(file.read_bytes("coupler/observables_history")),
               "the checkpoint '" << path << "' holds an unreadable observables history");
  const auto directory = std::filesystem::absolute(path).parent_path();
  restart_solid_file_ = (directory / file.string_attribute("solid_file")).string();
  LBMLSM_CHECK(std::filesystem::exists(restart_solid_file_),
               "the checkpoint '" << path << "' refers to the solid's file '" << restart_solid_file_
                                  << "', which does not exist");
  if (scene_.scenario().has_fluid()) {
    restart_fluid_file_ = (directory / file.string_attribute("fluid_file")).string();
    LBMLSM_CHECK(std::filesystem::exists(restart_fluid_file_),
                 "the checkpoint '" << path << "' refers to the fluid's file '" << restart_fluid_file_
                                    << "', which does not exist");
  }
}

}  // namespace lbmlsm::coupler
