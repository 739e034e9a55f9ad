// The checks of received messages (proto/src/wire_checks.cpp), which the participants and the
// coupler share. Each test is a regression of a case the fuzz harnesses of branch i11-fuzz
// assert or found: the refusal must name the field, the node or the sender, and a well-formed
// message must pass unchanged. No tolerances: the checks are exact.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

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
