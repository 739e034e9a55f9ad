// Writes the seed corpora of the message fuzz targets: small real envelopes as the coupler and
// the participants send them (a 4-node interface, as fuzz_coupler_reply assumes), each as the
// selector byte the targets read and the frames in fuzz_frames.hpp's layout: the arrays in the
// repeated fields (a peer without raw arrays) and, for the step messages, also as raw frames. Usage: fuzz_seeds DIR (writes DIR/participant_request
// and DIR/coupler_reply).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <cstdint>
#include <string>
#include <vector>

#include "lbmlsm/proto/coupling.pb.h"

namespace fs = std::filesystem;
using lbmlsm::proto::Envelope;

namespace {

void put_frame(std::ofstream& out, const void* data, std::size_t bytes) {
  const std::uint32_t count = static_cast<std::uint32_t>(bytes);
  out.write(reinterpret_cast<const char*>(&count), 4);
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(bytes));
}

void write(const fs::path& dir, const std::string& name, unsigned char selector, const Envelope& e,
           const std::vector<std::vector<double>>& raw = {}) {
  fs::create_directories(dir);
  std::ofstream out(dir / name, std::ios::binary);
  out.put(static_cast<char>(selector));
  const std::string header = e.SerializeAsString();
  put_frame(out, header.data(), header.size());
  for (const auto& frame : raw) put_frame(out, frame.data(), frame.size() * sizeof(double));
}

std::vector<double> wave(int n, double scale) {
  std::vector<double> v;
  for (int i = 0; i < n; ++i) v.push_back(scale * std::sin(1.0 + i));
  return v;
}

void fill(google::protobuf::RepeatedField<double>* values, int n, double scale) {
  for (int i = 0; i < n; ++i) values->Add(scale * std::sin(1.0 + i));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: fuzz_seeds DIR\n");
    return 2;
  }
  const fs::path root = argv[1];
  const fs::path p = root / "participant_request", c = root / "coupler_reply";

  Envelope solid_step;
  solid_step.mutable_solid_step()->set_step(3);
  fill(solid_step.mutable_solid_step()->mutable_fluid_forces(), 12, 1e-4);
  solid_step.mutable_solid_step()->set_want_observables(true);
  write(p, "solid_step", 3, solid_step);
  Envelope fluid_step;
  fluid_step.mutable_fluid_step()->set_step(3);
  fill(fluid_step.mutable_fluid_step()->mutable_positions(), 12, 8.0);
  fill(fluid_step.mutable_fluid_step()->mutable_velocities(), 12, 1e-3);
  fluid_step.mutable_fluid_step()->set_checkpoint_file("/tmp/checkpoint_3.fluid.h5");
  write(p, "fluid_step", 2, fluid_step);
  Envelope raw_fluid_step;
  raw_fluid_step.mutable_fluid_step()->set_step(3);
  raw_fluid_step.mutable_fluid_step()->set_positions_values(12);
  raw_fluid_step.mutable_fluid_step()->set_velocities_values(12);
  write(p, "fluid_step_raw", 2, raw_fluid_step, {wave(12, 8.0), wave(12, 1e-3)});
  Envelope shutdown;
  shutdown.mutable_shutdown()->set_success(true);
  shutdown.mutable_shutdown()->set_reason("done");
  write(p, "shutdown", 0, shutdown);
  Envelope error;
  error.mutable_error()->set_message("solid_solver reported an error at step 2: boom");
  error.mutable_error()->set_step(2);
  write(p, "error", 1, error);
  Envelope setup;
  auto* s = setup.mutable_setup();
  s->mutable_scenario()->set_name("seed");
  s->mutable_scenario()->set_steps(10);
  s->mutable_scenario()->mutable_shell()->set_middle_radius(8);
  s->mutable_scenario()->mutable_shell()->set_thickness(2);
  s->set_fluid_present(true);
  auto* in = s->mutable_interface();
  for (int k = 0; k < 4; ++k) in->add_node_ids(k);
  fill(in->mutable_reference_positions(), 12, 8.0);
  fill(in->mutable_initial_positions(), 12, 8.1);
  fill(in->mutable_initial_velocities(), 12, 0.0);
  in->set_node_mass(0.5);
  write(p, "setup", 2, setup);

  Envelope ready;
  *ready.mutable_ready()->mutable_interface() = *in;
  ready.mutable_ready()->mutable_plan()->set_node_count(100);
  ready.mutable_ready()->mutable_plan()->set_description("seed solid");
  ready.mutable_ready()->mutable_solid_observables()->set_kinetic_energy(0.0);
  ready.mutable_ready()->mutable_solid_observables()->mutable_center_of_mass()->set_x(8);
  write(c, "ready", 1, ready);
  Envelope state;
  state.mutable_solid_state()->set_step(5);
  fill(state.mutable_solid_state()->mutable_positions(), 12, 8.0);
  fill(state.mutable_solid_state()->mutable_velocities(), 12, 1e-3);
  state.mutable_solid_state()->mutable_observables()->set_elastic_energy(1e-6);
  state.mutable_solid_state()->mutable_timing()->set_compute_seconds(0.01);
  write(c, "solid_state", 7, state);
  Envelope forces;
  forces.mutable_fluid_forces()->set_step(5);
  fill(forces.mutable_fluid_forces()->mutable_forces(), 12, 1e-4);
  forces.mutable_fluid_forces()->mutable_observables()->set_fluid_mass(1000);
  forces.mutable_fluid_forces()->mutable_observables()->mutable_force_on_solid()->set_z(1e-5);
  write(c, "fluid_forces", 7, forces);
  Envelope raw_forces;
  raw_forces.mutable_fluid_forces()->set_step(5);
  raw_forces.mutable_fluid_forces()->set_forces_values(12);
  write(c, "fluid_forces_raw", 7, raw_forces, {wave(12, 1e-4)});
  Envelope raw_state;
  raw_state.mutable_solid_state()->set_step(5);
  raw_state.mutable_solid_state()->set_positions_values(12);
  raw_state.mutable_solid_state()->set_velocities_values(12);
  write(c, "solid_state_raw", 5, raw_state, {wave(12, 8.0), wave(12, 1e-3)});
  Envelope hello;
  hello.mutable_hello()->set_role(lbmlsm::proto::ROLE_SOLID);
  hello.mutable_hello()->set_protocol_version(1);
  hello.mutable_hello()->set_implementation("solid_solver 0.1.0");
  hello.mutable_hello()->add_capabilities("checkpoint");
  write(c, "hello", 0, hello);
  Envelope goodbye;
  goodbye.mutable_goodbye()->set_steps(5);
  goodbye.mutable_goodbye()->mutable_totals()->set_wait_seconds(0.5);
  write(c, "goodbye", 0, goodbye);
  return 0;
}
