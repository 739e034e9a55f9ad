// bench_solid_runs: what the short bond runs of the paper's shell cost the plane-sweep spring
// kernel (issue 9). Times SpringNetwork::compute_spring_forces (Eq. 9, each spring once) on
//  - the paper's shell (R = 50, h = 10: rows of ~20 nodes, so ~124 k bond runs per evaluation),
//  - a full box of about the same node count (rows of 68 nodes, runs up to the 256-bond limit),
// and prints CPU time per spring for each. The ratio is the share of the kernel's cost that comes
// from the number of runs (loop set-up, remainders, run-boundary stalls) rather than from the
// springs themselves (docs/performance.md, "Solid kernel: where the time goes").
//
// CPU time of the calling thread (CLOCK_THREAD_CPUTIME_ID), one thread, best of the repetitions:
// the figure least disturbed by other processes on a shared machine. Same positions noise for
// both networks (uniform ±0.05 Δx, fixed seed).
#include <omp.h>
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "lbmlsm/solid/spring_network.hpp"

namespace {

using lbmlsm::solid::NodeArrays;
using lbmlsm::solid::SpringNetwork;

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Maximal runs of consecutive z at fixed (x, y) in node order (the rows of the sweep's runs).
std::size_t row_segments(const std::vector<Eigen::Vector3i>& s) {
  std::size_t rows = s.empty() ? 0 : 1;
  for (std::size_t i = 1; i < s.size(); ++i) {
    rows += s[i].x() != s[i - 1].x() || s[i].y() != s[i - 1].y() || s[i].z() != s[i - 1].z() + 1;
  }
  return rows;
}

void measure(const char* name, const std::vector<Eigen::Vector3i>& sites, int repetitions) {
  const SpringNetwork net(sites, Eigen::Vector3d::Zero(), 67.5, 11.25);
  LBMLSM_CHECK(net.plane_sweep(), name << ": node order not sorted by x");
  NodeArrays x = net.reference_positions(), f;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> noise(-0.05, 0.05);
  for (std::size_t i = 0; i < x.size(); ++i) {
    x.x[i] += noise(rng), x.y[i] += noise(rng), x.z[i] += noise(rng);
  }
  double best = 1e300;
  for (int rep = 0; rep <= repetitions; ++rep) {  // rep 0: warm-up
    const double t0 = thread_cpu_seconds();
    for (int it = 0; it < 5; ++it) net.compute_spring_forces(x, f);
    if (rep > 0) best = std::min(best, (thread_cpu_seconds() - t0) / 5.0);
  }
  const std::size_t rows = row_segments(sites);
  std::printf(
      "%-16s %7zu nodes, %8zu springs, %6zu rows (%.1f nodes per row): forces %.3f ms CPU, "
      "%.3f ns CPU per spring\n",
      name, net.node_count(), net.bond_count(), rows,
      static_cast<double>(net.node_count()) / static_cast<double>(rows), 1e3 * best,
      1e9 * best / static_cast<double>(net.bond_count()));
}

}  // namespace

int main(int argc, char** argv) {
  try {
    int repetitions = 9;
    for (int i = 1; i < argc; ++i) {
      const std::string arg = argv[i];
      if (arg == "--help" || arg == "-h") {
        std::printf("usage: bench_solid_runs [--repetitions N]\n\n"
                    "Times the library sweep's spring forces on the paper's shell against a full\n68^3 box of about the same node count (the cost of short bond runs), 1 thread\n(docs/performance.md, \"Solid kernel: where the time goes\").\n"
                    "  --repetitions N  timed repetitions per variant (default 9)\n");
        return 0;
      }
      LBMLSM_CHECK(arg == "--repetitions" && i + 1 < argc,
                   "usage: bench_solid_runs [--repetitions N]  (got '" << arg << "')");
      repetitions = std::atoi(argv[++i]);
      LBMLSM_CHECK(repetitions >= 1, "--repetitions " << argv[i] << " must be >= 1");
    }
    omp_set_num_threads(1);
    std::vector<Eigen::Vector3i> box;
    for (int a = 0; a < 68; ++a)
      for (int b = 0; b < 68; ++b)
        for (int c = 0; c < 68; ++c) box.emplace_back(a, b, c);
    for (int round = 0; round < 2; ++round) {  // alternated: shell, box, shell, box
      measure("shell R=50 h=10", lbmlsm::solid::spherical_shell_sites(50.0, 10.0), repetitions);
      measure("box 68^3", box, repetitions);
    }
    return 0;
  } catch (const lbmlsm::Error& e) {
    std::fprintf(stderr, "bench_solid_runs: %s\n", e.what());
    return 1;
  }
}
