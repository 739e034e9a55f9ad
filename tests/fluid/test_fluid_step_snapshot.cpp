// FluidStepSnapshot (fluid_solver/app): a coupling step repeated from the restored start state
// is the same computation as the first one, bit for bit — what implicit coupling's
// sub-iterations rely on (docs/protocol.md, "Sub-iterations"). The interface breathes by ±4 %
// (R = 8: ±0.3 nodes) so that nodes are created and destroyed, and each rejected iteration
// moves it 0.4 nodes further out, so that the restore has to undo a different classification.
#include <gtest/gtest.h>
#include <omp.h>

#include <cmath>
#include <vector>

#include "fluid_process.hpp"
#include "fluid_step_snapshot.hpp"
#include "lbmlsm/common/scene.hpp"
#include "lbmlsm/fluid/fluid_guards.hpp"

namespace lbmlsm::fluid {
namespace {

proto::InterfaceNodes shell_nodes(const proto::Scenario& s) {
  const double b = s.shell().middle_radius() - 0.5 * s.shell().thickness();
  const double a = b + s.shell().thickness();
  proto::InterfaceNodes nodes;
  const int m = static_cast<int>(std::ceil(a));
  std::int64_t id = 0;
  for (int z = -m; z <= m; ++z)
    for (int y = -m; y <= m; ++y)
      for (int x = -m; x <= m; ++x) {
        const double r = std::sqrt(double(x * x + y * y + z * z));
        if (r < b || r >= a) continue;
        nodes.add_node_ids(id++);
        for (double p : {double(x), double(y), double(z)}) {
          nodes.add_reference_positions(p);
          nodes.add_initial_positions(p);
          nodes.add_initial_velocities(0.0);
        }
      }
  nodes.set_node_mass(s.shell().density());
  return nodes;
}

/// x = (1 + s(t)) X, v = s'(t) X with s = 0.04 sin(0.2 t) + extra.
void breathing(const proto::InterfaceNodes& nodes, int step, double extra, std::vector<double>& x,
               std::vector<double>& v) {
  const double s = 0.04 * std::sin(0.2 * step) + extra, ds = 0.008 * std::cos(0.2 * step);
  for (int i = 0; i < nodes.reference_positions_size(); ++i) {
    x[i] = (1 + s) * nodes.reference_positions(i);
    v[i] = ds * nodes.reference_positions(i);
  }
}

TEST(FluidStepSnapshot, RepeatedStepIsBitIdenticalToTheFirst) {
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);  // small lattice; results do not depend on it (tested elsewhere)
  const proto::Scenario s =
      parse_scene("shell { middle_radius: 8 thickness: 3 } fluid { } coupling { implicit { } }", "test").scenario();
  const proto::InterfaceNodes nodes = shell_nodes(s);
  FluidModel plain(s, nodes), repeated(s, nodes);
  FluidGuards plain_guards(plain.lattice(), 10), repeated_guards(repeated.lattice(), 10);
  plain_guards.reset(0);
  repeated_guards.reset(0);
  const std::size_t n3 = static_cast<std::size_t>(nodes.reference_positions_size());
  std::vector<double> x(n3), v(n3), f(n3), g(n3), start_x = repeated.setup_positions(),
                                                  start_v = repeated.setup_velocities();
  FluidStepSnapshot snapshot;
  std::int64_t created = 0, destroyed = 0;
  for (int step = 1; step <= 40; ++step) {
    breathing(nodes, step, 0.0, x, v);
    plain.step(x.data(), v.data(), f.data());
    plain_guards.after_step(step, plain.last_report(), false);
    created += plain.last_report().created;
    destroyed += plain.last_report().destroyed;

    snapshot.save(repeated, repeated_guards, step - 1, start_x.data(), start_v.data());
    std::vector<double> ox(n3), ov(n3);
    breathing(nodes, step, 0.05, ox, ov);  // a rejected iteration: the wall 0.4 nodes further out
    repeated.step(ox.data(), ov.data(), g.data());
    repeated_guards.after_step(step, repeated.last_report(), false);
    snapshot.restore(repeated, repeated_guards);
    repeated.step(x.data(), v.data(), g.data());
    repeated_guards.after_step(step, repeated.last_report(), false);
    start_x = x, start_v = v;

    ASSERT_EQ(f, g) << "forces at step " << step;
    ASSERT_EQ(plain.lattice().node_types(), repeated.lattice().node_types()) << "step " << step;
    const proto::FluidObservables a = plain.observables(), b = repeated.observables();
    ASSERT_EQ(a.SerializeAsString(), b.SerializeAsString()) << "observables at step " << step;
  }
  // The motion did create and destroy nodes, so the restore undid classifications.
  EXPECT_GT(created, 0);
  EXPECT_GT(destroyed, 0);
  omp_set_num_threads(threads);
}

}  // namespace
}  // namespace lbmlsm::fluid
