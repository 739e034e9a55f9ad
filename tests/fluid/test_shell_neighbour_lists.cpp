// ShellCoupling Verlet lists (paper Sec. II C; docs/performance.md): the (link, LSM node) lists
// reused until a node has moved more than skin/2 give the same wall velocities and forces, bit
// for bit, as lists rebuilt every step.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "shell_test_support.hpp"

namespace lbmlsm::fluid {
namespace {

// The shell set-up of shell_test_support.hpp.
using namespace test;

TEST(ShellCoupling, VerletReuseIsBitIdenticalToRebuildingEveryStep) {
  const int steps = 10;
  const ShellRun reuse = run_shell(2, false, steps);
  const ShellRun fresh = run_shell(2, true, steps);
  expect_bit_identical(reuse, fresh, "reused and rebuilt lists");
  ASSERT_EQ(fresh.reports.size(), static_cast<std::size_t>(steps));
  for (const CouplingStepReport& report : fresh.reports) EXPECT_TRUE(report.neighbour_lists_rebuilt);
  // The reusing run rebuilt exactly when a node had moved more than skin/2 = 0.5 since the last
  // build: replay the displacement of the fastest node.
  const std::vector<Eigen::Vector3d> offsets = shell_offsets(10.0, 17.0);
  Motion m{Eigen::Vector3d(19.6, 20.3, 19.8)};
  std::vector<double> x, v, built;
  apply(m, offsets, built, v);
  int rebuilds = 0, reused_with_new_links = 0;
  for (int s = 0; s < steps; ++s) {
    const double t = s + 1.0;
    m.strain = 0.012 * std::sin(0.7 * t);
    m.shift = Eigen::Vector3d(0.09 * t, -0.04 * t, 0.02 * t);
    apply(m, offsets, x, v);
    double max_d = 0;
    for (std::size_t j = 0; j < offsets.size(); ++j)
      max_d = std::max(max_d, (at(x, j) - at(built, j)).norm());
    const CouplingStepReport& rep = reuse.reports[static_cast<std::size_t>(s)];
    std::printf("[ verlet ] step %d: max displacement %.3f, rebuilt %d, new links %lld of %lld\n",
                s, max_d, int(rep.neighbour_lists_rebuilt), static_cast<long long>(rep.new_links),
                static_cast<long long>(rep.boundary_links));
    // Rebuilt iff a node moved more than skin/2 = 0.5 since the last build.
    EXPECT_EQ(rep.neighbour_lists_rebuilt, max_d > 0.5)
        << "step " << s << ", max displacement " << max_d;
    if (rep.neighbour_lists_rebuilt) {
      built = x;
      ++rebuilds;
    } else if (rep.new_links > 0) {
      ++reused_with_new_links;
    }
  }
  EXPECT_GE(rebuilds, 1);
  EXPECT_LE(rebuilds, 4);
  EXPECT_GE(reused_with_new_links, 3);  // the incremental path (lists for new links only) ran
}

}  // namespace
}  // namespace lbmlsm::fluid
