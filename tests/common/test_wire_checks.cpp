// The checks of received messages (proto/src/wire_checks.cpp), which the participants and the
// coupler share. Each test is a regression of a case the fuzz harnesses of branch i11-fuzz
// assert or found: the refusal must name the field, the node or the sender, and a well-formed
// message must pass unchanged. No tolerances: the checks are exact.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "lbmlsm/common/wire_checks.hpp"

using namespace lbmlsm;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

proto::InterfaceNodes four_nodes() {
  proto::InterfaceNodes in;
  for (int k = 0; k < 4; ++k) {
    in.add_node_ids(10 * k + 7);
    for (int c = 0; c < 3; ++c) {
      in.add_reference_positions(k + c);
      in.add_initial_positions(k + c + 0.1);
      in.add_initial_velocities(0.0);
    }
  }
  in.set_node_mass(0.5);
  return in;
}

/// The message of the lbmlsm::Error that `f` throws ("" when it throws none).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

}  // namespace

TEST(WireChecks, InterfaceWithShortInitialVelocitiesIsRefused) {
  // i11-fuzz finding 1: the fluid read 3n initial velocities after checking only positions.
  proto::InterfaceNodes in = four_nodes();
  EXPECT_EQ(error_of([&] { check_interface_nodes(in, "solid_solver"); }), "");
  in.mutable_initial_velocities()->RemoveLast();
  const std::string e = error_of([&] { check_interface_nodes(in, "solid_solver"); });
  EXPECT_TRUE(contains(e, "solid_solver sent 11 interface initial velocity values for 4 interface nodes "
                          "(expected 12)")) << e;
}

TEST(WireChecks, InterfaceWithMissingInitialPositionsOrReferenceIsRefused) {
  proto::InterfaceNodes in = four_nodes();
  in.clear_initial_positions();
  EXPECT_TRUE(contains(error_of([&] { check_interface_nodes(in, "p"); }), "0 interface initial position values"));
  in = four_nodes();
  in.add_reference_positions(1.0);
  EXPECT_TRUE(contains(error_of([&] { check_interface_nodes(in, "p"); }), "13 interface reference position values"));
}

TEST(WireChecks, InterfaceWithNonFiniteValueOrMassIsRefusedNamingNodeAndComponent) {
  proto::InterfaceNodes in = four_nodes();
  in.set_initial_positions(7, kNaN);  // node 2, component y
  const std::string e = error_of([&] { check_interface_nodes(in, "p"); });
  EXPECT_TRUE(contains(e, "non-finite interface initial position value (nan) for interface node 2, component y")) << e;
  in = four_nodes();
  in.set_node_mass(-1.0);
  EXPECT_TRUE(contains(error_of([&] { check_interface_nodes(in, "p"); }), "node mass -1"));
  in.set_node_mass(kInf);
  EXPECT_TRUE(contains(error_of([&] { check_interface_nodes(in, "p"); }), "node mass inf"));
}

TEST(WireChecks, GarbageFrameIsRefusedNamingPeerAndSize) {
  const std::string garbage = "\xff\xff\xff\xff\xff";  // a truncated varint tag
  const std::string e = error_of([&] { decode_envelope(garbage.data(), garbage.size(), "solid_solver"); });
  EXPECT_TRUE(contains(e, "malformed message from solid_solver (5 bytes)")) << e;
  proto::Envelope ok;
  ok.mutable_shutdown()->set_reason("done");
  const std::string bytes = ok.SerializeAsString();
  EXPECT_EQ(decode_envelope(bytes.data(), bytes.size(), "coupler").shutdown().reason(), "done");
}

TEST(WireChecks, RawFramesMustMatchTheDeclaredCounts) {
  // docs/protocol.md, "Raw array frames": one frame per array, 8 bytes per declared value.
  proto::Envelope e;
  e.mutable_fluid_forces()->set_step(1);
  e.mutable_fluid_forces()->set_forces_values(2);
  const std::string header = e.SerializeAsString();
  const double values[2] = {1.5, -2.0};
  auto decode = [&](std::size_t bytes, int frames) {
    std::vector<zmq::message_t> extra;
    for (int k = 0; k < frames; ++k) extra.emplace_back(values, bytes);
    std::int64_t received = 0;
    CouplingMessage m = decode_coupling_message(zmq::message_t(header.data(), header.size()),
                                                std::move(extra), "fluid_solver", received);
    EXPECT_EQ(received, static_cast<std::int64_t>(header.size() + frames * bytes));
    return m;
  };
  const CouplingMessage m = decode(16, 1);
  ASSERT_EQ(m.arrays.size(), 1u);
  EXPECT_EQ(m.arrays[0].to_vector(), std::vector<double>({1.5, -2.0}));
  std::string err = error_of([&] { decode(8, 1); });
  EXPECT_TRUE(contains(err, "fluid_forces.forces_values = 2 declares 16 bytes, array frame 1 has 8 bytes")) << err;
  err = error_of([&] { decode(16, 2); });
  EXPECT_TRUE(contains(err, "fluid_forces has 1 array frames, the message carries 2 frames")) << err;
  err = error_of([&] { decode(16, 0); });
  EXPECT_TRUE(contains(err, "forces_values = 2, but no array frames follow the header")) << err;
}

TEST(WireChecks, StepRequestOfWrongKindStepOrWithNaNIsRefused) {
  CouplingMessage request;
  request.envelope.mutable_fluid_step()->set_step(4);
  for (int i = 0; i < 12; ++i) request.envelope.mutable_fluid_step()->add_positions(i);
  for (int i = 0; i < 12; ++i) request.envelope.mutable_fluid_step()->add_velocities(0.0);
  request.envelope.mutable_fluid_step()->set_velocities(5, kInf);
  CouplingMessage good(request.envelope);
  good.envelope.mutable_fluid_step()->set_velocities(5, 0.0);
  arrays_from_fields(good);
  arrays_from_fields(request);
  EXPECT_TRUE(check_step_request(good, proto::Envelope::kFluidStep, 3));
  EXPECT_TRUE(contains(error_of([&] { check_step_request(good, proto::Envelope::kFluidStep, 4); }),
                       "expected step 5, coupler sent step 4"));
  EXPECT_TRUE(contains(error_of([&] { check_step_request(good, proto::Envelope::kSolidStep, 3); }),
                       "expected solid_step or shutdown, got fluid_step"));
  const std::string e = error_of([&] { check_step_request(request, proto::Envelope::kFluidStep, 3); });
  EXPECT_TRUE(contains(e, "fluid_step.velocities[5] = inf (interface node 1, component z) at step 4")) << e;
  CouplingMessage shutdown;
  shutdown.envelope.mutable_shutdown();
  EXPECT_FALSE(check_step_request(shutdown, proto::Envelope::kSolidStep, 0));
}

// arrays_checked (docs/protocol.md, "What a participant checks"): the coupler has read these
// very values already, so the participant's NaN/Inf pass is skipped; order and kind are still
// checked, and without the flag (any other coupler, replay) the NaN is refused as before.
TEST(WireChecks, ArraysCheckedSkipsOnlyTheFinitePass) {
  for (const auto body : {proto::Envelope::kSolidStep, proto::Envelope::kFluidStep}) {
    CouplingMessage request;
    if (body == proto::Envelope::kSolidStep) {
      request.envelope.mutable_solid_step()->set_step(2);
      for (int i = 0; i < 6; ++i) request.envelope.mutable_solid_step()->add_fluid_forces(i == 4 ? kNaN : 1.0);
    } else {
      request.envelope.mutable_fluid_step()->set_step(2);
      for (int i = 0; i < 6; ++i) request.envelope.mutable_fluid_step()->add_positions(1.0);
      for (int i = 0; i < 6; ++i) request.envelope.mutable_fluid_step()->add_velocities(i == 4 ? kNaN : 0.0);
    }
    arrays_from_fields(request);
    const std::string e = error_of([&] { check_step_request(request, body, 1); });
    EXPECT_TRUE(contains(e, "[4] = nan (interface node 1, component y) at step 2")) << e;
    if (body == proto::Envelope::kSolidStep) request.envelope.mutable_solid_step()->set_arrays_checked(true);
    else request.envelope.mutable_fluid_step()->set_arrays_checked(true);
    EXPECT_TRUE(check_step_request(request, body, 1));
    EXPECT_TRUE(contains(error_of([&] { check_step_request(request, body, 2); }), "expected step 3, coupler sent step 2"));
  }
}

// Implicit coupling's sub-iterations (docs/protocol.md, "Sub-iterations"): iteration k > 0 of
// the step just computed, in order, and only to a participant that can repeat a step.
TEST(WireChecks, SubIterationsComeInOrderAndOnlyToARepeatableParticipant) {
  CouplingMessage request;
  request.envelope.mutable_solid_step()->set_step(4);
  request.envelope.mutable_solid_step()->set_iteration(2);
  arrays_from_fields(request);
  // After iteration 1 of step 4: iteration 2 of step 4 is next, as is step 5.
  EXPECT_TRUE(check_step_request(request, proto::Envelope::kSolidStep, StepPosition{4, 1, true}));
  std::string e = error_of([&] { check_step_request(request, proto::Envelope::kSolidStep, StepPosition{4, 1, false}); });
  EXPECT_TRUE(contains(e, "iteration 2 of step 4, but this participant cannot repeat a step")) << e;
  EXPECT_TRUE(contains(e, "implicit_coupling")) << e;
  // The plain overload is a participant without the capability.
  EXPECT_TRUE(contains(error_of([&] { check_step_request(request, proto::Envelope::kSolidStep, 4); }),
                       "cannot repeat a step"));
  e = error_of([&] { check_step_request(request, proto::Envelope::kSolidStep, StepPosition{4, 0, true}); });
  EXPECT_TRUE(contains(e, "expected step 5 or iteration 1 of step 4, coupler sent iteration 2 of step 4")) << e;
  e = error_of([&] { check_step_request(request, proto::Envelope::kSolidStep, StepPosition{3, 1, true}); });
  EXPECT_TRUE(contains(e, "expected step 4 or iteration 2 of step 3, coupler sent iteration 2 of step 4")) << e;
  request.envelope.mutable_solid_step()->set_iteration(-1);
  EXPECT_TRUE(contains(error_of([&] { check_step_request(request, proto::Envelope::kSolidStep, StepPosition{4, 0, true}); }),
                       "coupler sent iteration -1 of step 4"));
  request.envelope.mutable_solid_step()->set_iteration(0);
  request.envelope.mutable_solid_step()->set_step(5);
  EXPECT_TRUE(check_step_request(request, proto::Envelope::kSolidStep, StepPosition{4, 3, true}));
}

TEST(WireChecks, SolidArraysOfWrongSizeOrWithNaNAreRefused) {
  const proto::InterfaceNodes in = four_nodes();
  std::vector<double> x(12, 1.0), v(12, 0.0);
  EXPECT_EQ(error_of([&] { check_solid_arrays(ArrayFrame(x.data(), 12), ArrayFrame(v.data(), 12), 2, in, "s"); }), "");
  EXPECT_TRUE(contains(error_of([&] { check_solid_arrays(ArrayFrame(x.data(), 12), ArrayFrame(v.data(), 11), 2, in, "s"); }),
                       "12 positions and 11 velocities for 4 interface nodes at step 2"));
  x[9] = kNaN;  // node index 3 = id 37, component x
  const std::string e = error_of([&] { check_solid_arrays(ArrayFrame(x.data(), 12), ArrayFrame(v.data(), 12), 2, in, "solid_solver"); });
  EXPECT_TRUE(contains(e, "non-finite position value (nan) at step 2 for interface node 37 (index 3), component x")) << e;
}

TEST(WireChecks, FluidForcesOfWrongStepSizeOrWithNaNAreRefused) {
  const proto::InterfaceNodes in = four_nodes();
  proto::FluidForces header;
  header.set_step(2);
  std::vector<double> f(13);
  for (int i = 0; i < 13; ++i) f[i] = 1e-4 * i;
  EXPECT_EQ(error_of([&] { check_fluid_forces(header, ArrayFrame(f.data(), 12), 2, in, "fluid_solver"); }), "");
  EXPECT_TRUE(contains(error_of([&] { check_fluid_forces(header, ArrayFrame(f.data(), 12), 1, in, "fluid_solver"); }),
                       "fluid answered step 2 to a request for step 1"));
  EXPECT_TRUE(contains(error_of([&] { check_fluid_forces(header, ArrayFrame(f.data(), 13), 2, in, "fluid_solver"); }),
                       "fluid sent 13 force values, expected 12"));
  f[4] = -kInf;
  EXPECT_TRUE(contains(error_of([&] { check_fluid_forces(header, ArrayFrame(f.data(), 12), 2, in, "fluid_solver"); }),
                       "non-finite force value (-inf) at step 2 for interface node 17 (index 1), component y"));
  header.mutable_observables()->mutable_force_on_solid()->set_y(-kInf);
  EXPECT_TRUE(contains(error_of([&] { check_finite_message(header.observables(), "fluid_solver", 2, "observables"); }),
                       "observables at step 2: force_on_solid.y = -inf"));
}

// first_non_finite_index tests blocks of 512 values without an early exit and searches only a
// block that holds a non-finite value: the index must be that of a plain first-match loop for
// every kind of non-finite value (quiet and signalling NaN, NaN with a sign or payload, ±inf),
// at block edges, with several in one array, and never for finite extremes (largest, smallest
// subnormal, −0).
TEST(WireChecks, FirstNonFiniteIndexEqualsAPlainLoopAtEveryBlockEdge) {
  const auto plain = [](const std::vector<double>& v) {
    for (std::size_t i = 0; i < v.size(); ++i)
      if (!std::isfinite(v[i])) return static_cast<long>(i);
    return -1L;
  };
  const double odd_nan = -std::numeric_limits<double>::signaling_NaN();
  double payload_nan;
  const std::uint64_t payload_bits = 0x7ff0000000000001ULL;  // smallest-payload NaN
  std::memcpy(&payload_nan, &payload_bits, sizeof payload_nan);
  const double finite_extremes[] = {std::numeric_limits<double>::max(),
                                    -std::numeric_limits<double>::max(),
                                    std::numeric_limits<double>::denorm_min(), -0.0, 1e308};
  int cases = 0;
  for (const std::size_t size : {std::size_t{0}, std::size_t{1}, std::size_t{511},
                                 std::size_t{512}, std::size_t{513}, std::size_t{1536},
                                 std::size_t{2000}}) {
    std::vector<double> v(size);
    for (std::size_t i = 0; i < size; ++i) v[i] = finite_extremes[i % 5] * ((i % 3) ? 1 : -1);
    EXPECT_EQ(first_non_finite_index(v.data(), v.size()), -1) << size;
    for (const double bad : {kNaN, -kNaN, kInf, -kInf, odd_nan, payload_nan}) {
      for (const std::size_t at : {std::size_t{0}, std::size_t{510}, std::size_t{511},
                                   std::size_t{512}, std::size_t{1023}, std::size_t{1024},
                                   size - 1}) {
        if (at >= size) continue;
        std::vector<double> w = v;
        w[at] = bad;
        if (at + 700 < size) w[at + 700] = kNaN;  // a later one does not matter
        ASSERT_EQ(first_non_finite_index(w.data(), w.size()), plain(w)) << size << " " << at;
        ASSERT_EQ(plain(w), static_cast<long>(at));
        ++cases;
      }
    }
  }
  EXPECT_GT(cases, 100);
}
