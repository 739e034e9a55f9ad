// bench_solid: spring updates per second of lbmlsm::solid on the paper's elastic shell
// (Buxton et al. 2005, Sec. III A: R = 50, h = 10, E = 67.5, ρ_s = 11.25).
//
// One "spring update" is one {100}/{110} spring evaluated in one LSM (velocity Verlet) step:
// bond_count() × substeps per coupling step. (The per-node gather evaluates every spring from
// both ends, so the kernel actually does twice as many bond-force evaluations.) One "node
// update" is one node advanced by one LSM step. Timings are wall clock (std::chrono), median of
// the repetitions after one untimed warm-up repetition.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/solid/lattice_spring_solver.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "lbmlsm/solid/time_step_stability.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

struct Options {
  int threads = 0;  // 0: OpenMP default
  double radius = 50.0;
  double thickness = 10.0;
  int steps = 20;  // coupling steps per repetition
  int repetitions = 5;
  int substeps = 0;  // 0: chosen by check_stability
};

void usage(const char* argv0) {
  std::printf(
      "usage: %s [--threads N] [--radius R] [--thickness H] [--steps N] [--repetitions N]\n"
      "          [--substeps N]\n"
      "Times the lattice spring solver (velocity Verlet, paper Eq. 11) on a spherical shell\n"
      "with E = 67.5, rho_s = 11.25 (paper Sec. III A).\n"
      "  --threads N      OpenMP threads (default: OpenMP default)\n"
      "  --radius R       shell middle radius (default 50)\n"
      "  --thickness H    shell thickness (default 10)\n"
      "  --steps N        coupling steps per timed repetition (default 20)\n"
      "  --repetitions N  timed repetitions, >= 3 (default 5); the median is reported\n"
      "  --substeps N     LSM substeps per coupling step (default 0 = chosen for stability)\n",
      argv0);
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      usage(argv[0]);
      std::exit(0);
    }
    LBMLSM_CHECK(i + 1 < argc, "option " << arg << " needs a value (see --help)");
    const char* value = argv[++i];
    char* end = nullptr;
    const double v = std::strtod(value, &end);
    LBMLSM_CHECK(end != value && *end == '\0',
                 "option " << arg << ": '" << value << "' is not a number");
    const bool integral = std::abs(v) < 1e9 && v == std::floor(v);
    const bool known = arg == "--radius" || arg == "--thickness" || arg == "--threads" ||
                       arg == "--steps" || arg == "--repetitions" || arg == "--substeps";
    LBMLSM_CHECK(known, "unknown option " << arg << " (see --help)");
    if (arg == "--radius") {
      o.radius = v;
    } else if (arg == "--thickness") {
      o.thickness = v;
    } else {
      LBMLSM_CHECK(integral, "option " << arg << ": '" << value << "' is not an integer");
      if (arg == "--threads") {
        o.threads = static_cast<int>(v);
      } else if (arg == "--steps") {
        o.steps = static_cast<int>(v);
      } else if (arg == "--repetitions") {
        o.repetitions = static_cast<int>(v);
      } else {
        o.substeps = static_cast<int>(v);
      }
    }
  }
  LBMLSM_CHECK(o.threads >= 0, "--threads " << o.threads << " must be >= 0");
  LBMLSM_CHECK(o.steps >= 1, "--steps " << o.steps << " must be >= 1");
  LBMLSM_CHECK(o.repetitions >= 3, "--repetitions " << o.repetitions << " must be >= 3");
  return o;
}

int run(const Options& o) {
  using namespace lbmlsm::solid;
  if (o.threads > 0) omp_set_num_threads(o.threads);
  const int threads = omp_get_max_threads();
  const double E = 67.5, rho = 11.25;
  const Eigen::Vector3d center(0.0, 0.0, 0.0);

  Clock::time_point t0 = Clock::now();
  SpringNetwork network(spherical_shell_sites(o.radius, o.thickness), center, E, rho);
  const double build_s = seconds_since(t0);
  t0 = Clock::now();
  const StabilityReport stability = check_stability(network, o.substeps, 1.0);
  const double stability_s = seconds_since(t0);
  const std::size_t nodes = network.node_count();
  const std::size_t bonds = network.bond_count();
  std::printf(
      "setup: network %.3f s, stability check %.3f s (omega_max = %.4f, bound %.4f, "
      "limit dt = %.4f, LSM dt = %.4f)\n",
      build_s, stability_s, stability.omega_max, stability.omega_max_bound,
      stability.stability_limit_dt, stability.lsm_time_step);

  LatticeSpringSolver solver(std::move(network), stability.substeps, 1.0);
  solver.apply_radial_strain(center, 0.01);  // the paper's breathing-mode start

  std::vector<double> times;
  for (int rep = 0; rep <= o.repetitions; ++rep) {  // rep 0: warm-up
    t0 = Clock::now();
    for (int s = 0; s < o.steps; ++s) solver.advance();
    const double t = seconds_since(t0);
    if (rep > 0) times.push_back(t);
  }
  std::sort(times.begin(), times.end());
  const double median = times[times.size() / 2];
  const double lsm_steps = static_cast<double>(o.steps) * stability.substeps;
  const double spring_rate = static_cast<double>(bonds) * lsm_steps / median;
  const double node_rate = static_cast<double>(nodes) * lsm_steps / median;
  std::printf(
      "solid R=%g h=%g: %zu nodes, %.3g bonds, %d substeps: %.3g spring updates/s, %.3g node "
      "updates/s (%d threads, median of %d)\n",
      o.radius, o.thickness, nodes, static_cast<double>(bonds), stability.substeps, spring_rate,
      node_rate, threads, o.repetitions);
  std::printf(
      "timing: %d coupling steps per repetition, median %.4f s (min %.4f, max %.4f); "
      "mean radial displacement now %.3e\n",
      o.steps, median, times.front(), times.back(),
      solver.observables(center).mean_radial_displacement);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(parse(argc, argv));
  } catch (const lbmlsm::Error& e) {
    std::fprintf(stderr, "bench_solid: %s\n", e.what());
    return 1;
  }
}
