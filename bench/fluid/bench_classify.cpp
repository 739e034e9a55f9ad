// bench_classify: the classification part of ShellCoupling::prepare_step() (paper Sec. II C:
// the √3/2 coverage test, creation and destruction of fluid nodes, Eqs. 12–16 context) on the
// paper-scale filled breathing shell, part by part, as `lbmlsm bench coupled` counts it
// ("classification" = input + Verlet test, coverage and conversions, update_geometry(), list
// maintenance; Eq. 13 is reported apart).
//
// Geometry (the filled breathing scene, scenarios/breathing_filled.textproto, as the solid sends
// it): a 118³ box, interface LSM nodes at the integer offsets X from the centre with
// 45 ≤ |X| ≤ 52 (b = R − h/2 = 45 to b + D + 2, D = 5: 207 k nodes), breathing as
// x = c + X (1 + ε(t)), ε(t) = ε_0 cos(ω t), v = X ε'(t), with the scene's initial strain
// ε_0 = 0.01 and the measured filled-mode frequency ω = 0.0171631 (docs/validation.md). The
// lattice is stepped and the forces spread between prepare_step() calls, as in a run.
//
// --velocity VX adds a rigid translation along x, x += (VX t, 0, 0), v += (VX, 0, 0): with
// --strain 0 --velocity -0.02 the shell moves as the impact scene's before contact
// (scenarios/impact_hard_filled.textproto: shell and fluid start at v_x = -0.02); the box is
// longer in x by the distance travelled, the shell starting at the end it moves away from.
//
// Times: wall seconds of each part (CouplingStepReport) and process CPU seconds of the whole
// prepare_step() minus the Eq. (13) share (run with OMP_WAIT_POLICY=passive: waiting threads do
// not count). The machine may be shared: compare runs alternated in one window, or use
// instruction counts (valgrind --tool=callgrind with a small --radius).
#include <malloc.h>
#include <omp.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <string>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/fluid/fast_fluid_lattice.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"

namespace {

using namespace lbmlsm::fluid;

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// FNV-1a over the bytes of the values (doubles by their bits): equal for equal results.
struct Hash {
  std::uint64_t value = 14695981039346656037ull;
  void bytes(const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t k = 0; k < n; ++k) value = (value ^ c[k]) * 1099511628211ull;
  }
  void add(double v) { bytes(&v, sizeof v); }
  void add(long long v) { bytes(&v, sizeof v); }
  void add(std::int64_t v) { bytes(&v, sizeof v); }
  void add(int v) { bytes(&v, sizeof v); }
  void add(const Eigen::Vector3d& v) {
    for (int c = 0; c < 3; ++c) add(v[c]);
  }
};

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

void usage() {
  std::printf(
      "usage: bench_classify [--steps N] [--radius B] [--strain E] [--omega W] [--no-lattice]\n"
      "  Times the classification parts of ShellCoupling::prepare_step() on the filled\n"
      "  breathing shell (defaults: the paper's, B = 45, box 2 (B + h) + 8 with h = 10).\n"
      "  --steps N      coupling steps (default 60)\n"
      "  --radius B     inner radius of the shell (default 45)\n"
      "  --strain E     initial radial strain (default 0.01, the scene's)\n"
      "  --omega W      breathing angular frequency (default 0.0171631, the filled mode)\n"
      "  --velocity VX  rigid translation along x (lattice units per step) on top of the\n"
      "                 breathing; --strain 0 --velocity -0.02 is the impact scene's shell\n"
      "  --no-lattice   do not step the lattice or spread forces (the classification alone)\n"
      "  --verbose      one line per step with a geometry change or a list rebuild\n"
      "  --checksum     hash every step's results (list sizes, Eq. 13 sums and velocities,\n"
      "                 forces, created nodes' distributions) to compare builds; not timed\n"
      "  Run with OMP_WAIT_POLICY=passive OMP_NUM_THREADS=2.\n");
}

}  // namespace

int main(int argc, char** argv) try {
  // As the fluid process does (proto/src/participant.cpp): arrays below 32 MB stay on the heap
  // when freed, so that a reallocated list array reuses its pages instead of faulting in fresh
  // ones (the process's cost, not a bench artefact).
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  int steps = 60;
  double radius = 45.0, strain = 0.01, omega = 0.0171631, velocity = 0.0;
  bool lattice_steps = true, verbose = false, checksum = false;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--help" || arg == "-h") {
      usage();
      return 0;
    } else if (arg == "--steps" && a + 1 < argc) {
      steps = std::atoi(argv[++a]);
    } else if (arg == "--radius" && a + 1 < argc) {
      radius = std::atof(argv[++a]);
    } else if (arg == "--strain" && a + 1 < argc) {
      strain = std::atof(argv[++a]);
    } else if (arg == "--omega" && a + 1 < argc) {
      omega = std::atof(argv[++a]);
    } else if (arg == "--velocity" && a + 1 < argc) {
      velocity = std::atof(argv[++a]);
    } else if (arg == "--no-lattice") {
      lattice_steps = false;
    } else if (arg == "--verbose") {
      verbose = true;
    } else if (arg == "--checksum") {
      checksum = true;
    } else {
      std::fprintf(stderr, "bench_classify: unknown argument '%s' (see --help)\n", arg.c_str());
      return 2;
    }
  }
  LBMLSM_CHECK(steps >= 1 && radius >= 8.0 && std::isfinite(strain) && std::isfinite(omega) &&
                   std::isfinite(velocity) && std::abs(velocity) < 0.5,
               "bench_classify: need --steps >= 1, --radius >= 8, finite --strain and --omega, "
               "|--velocity| < 0.5");
  const double D = 5.0, h = 10.0;
  const int box = static_cast<int>(std::ceil(2.0 * (radius + h))) + 8;
  // The distance travelled lengthens the box in x (none without --velocity: the breathing
  // bench's box and centre as before).
  const int travel = static_cast<int>(std::ceil(std::abs(velocity) * steps));
  const int box_x = box + travel;
  Eigen::Vector3d centre = Eigen::Vector3d::Constant(std::floor(0.5 * box));
  if (velocity < 0.0) centre.x() += travel;
  std::vector<Eigen::Vector3d> offsets;
  const double reach = radius + D + 2.0;
  const int m = static_cast<int>(std::ceil(reach));
  for (int z = -m; z <= m; ++z)
    for (int y = -m; y <= m; ++y)
      for (int x = -m; x <= m; ++x) {
        const double r = std::sqrt(double(x * x + y * y + z * z));
        if (r >= radius && r <= reach) offsets.emplace_back(x, y, z);
      }
  const auto positions = [&](double t, std::vector<double>& x, std::vector<double>& v) {
    const double e = strain * std::cos(omega * t), rate = -strain * omega * std::sin(omega * t);
    x.resize(3 * offsets.size());
    v.resize(3 * offsets.size());
    for (std::size_t j = 0; j < offsets.size(); ++j)
      for (int c = 0; c < 3; ++c) {
        x[3 * j + c] = centre[c] + offsets[j][c] * (1.0 + e);
        v[3 * j + c] = offsets[j][c] * rate;
      }
    if (velocity != 0.0)
      for (std::size_t j = 0; j < offsets.size(); ++j) {
        x[3 * j] += velocity * t;
        v[3 * j] += velocity;
      }
  };
  std::vector<double> x, v, forces(3 * offsets.size());
  positions(0.0, x, v);
  std::vector<double> reference(3 * offsets.size());
  for (std::size_t j = 0; j < offsets.size(); ++j)
    for (int c = 0; c < 3; ++c) reference[3 * j + c] = centre[c] + offsets[j][c];

  const Grid grid(box_x, box, box);
  FastFluidLattice lattice(grid, 1.0, RelaxationParameters{-1.0, -1.0});
  ShellCoupling coupling(lattice, reference, D, centre);
  double t0 = omp_get_wtime();
  coupling.initialize(x.data());
  coupling.prepare_step(x.data(), v.data());  // as FluidModel: the set-up step
  std::printf("threads %d, box %d x %d^2, interface nodes %zu, fluid nodes %lld, links %zu; "
              "initialize %.2f s\n",
              omp_get_max_threads(), box_x, box, offsets.size(),
              static_cast<long long>(lattice.fluid_node_count()), lattice.boundary_links().size(),
              omp_get_wtime() - t0);

  Hash hash;
  std::vector<double> input, classify, geometry, lists, eq13, cpu_classification, wall_classification;
  long long created = 0, destroyed = 0, changed = 0, rebuilds = 0, new_links = 0;
  for (int step = 1; step <= steps; ++step) {
    positions(static_cast<double>(step), x, v);
    const double c0 = cpu_seconds();
    t0 = omp_get_wtime();
    const CouplingStepReport r = coupling.prepare_step(x.data(), v.data());
    const double wall = omp_get_wtime() - t0, cpu = cpu_seconds() - c0;
    // Eq. (13) is the last part of prepare_step(): its CPU share by its wall share.
    const double share = r.seconds_wall_velocity / std::max(wall, 1e-12);
    cpu_classification.push_back(cpu * (1.0 - share));
    wall_classification.push_back(wall - r.seconds_wall_velocity);
    input.push_back(r.seconds_input);
    classify.push_back(r.seconds_classify);
    geometry.push_back(r.seconds_geometry);
    lists.push_back(r.seconds_lists);
    eq13.push_back(r.seconds_wall_velocity);
    created += r.created;
    destroyed += r.destroyed;
    changed += r.geometry_changed ? 1 : 0;
    rebuilds += r.neighbour_lists_rebuilt ? 1 : 0;
    new_links += r.new_links;
    if (verbose && (r.geometry_changed || r.neighbour_lists_rebuilt))
      std::printf("step %4d: created %lld, destroyed %lld, new links %lld%s: input %.2f, coverage "
                  "%.2f, geometry %.2f, lists %.2f ms (wall)\n",
                  step, static_cast<long long>(r.created), static_cast<long long>(r.destroyed),
                  static_cast<long long>(r.new_links), r.neighbour_lists_rebuilt ? ", rebuilt" : "",
                  1e3 * r.seconds_input, 1e3 * r.seconds_classify, 1e3 * r.seconds_geometry,
                  1e3 * r.seconds_lists);
    if (checksum) {
      hash.add(coupling.candidate_pairs());
      hash.add(coupling.candidate_blocks());
      hash.add(coupling.evaluated_blocks());
      const std::vector<BoundaryLink>& links = lattice.boundary_links();
      hash.add(static_cast<long long>(links.size()));
      for (std::size_t b = 0; b < links.size(); ++b) {
        hash.add(links[b].node);
        hash.add(links[b].direction);
        hash.add(links[b].wall_velocity);
        hash.add(coupling.link_weight_sum(static_cast<Index>(b)));
      }
      if (r.created > 0) {  // the distributions of every fluid node (the created ones' Eq. 3)
        std::array<double, 19> f{};
        for (Index node = 0; node < grid.size(); ++node) {
          if (lattice.node_type(node) != NodeType::FLUID) continue;
          lattice.get_distributions(node, f.data());
          for (double q : f) hash.add(q);
        }
      }
    }
    if (lattice_steps) {
      lattice.step();
      coupling.spread_forces(forces.data());
      if (checksum)
        for (double q : forces) hash.add(q);
    }
  }
  std::printf("%d steps: created %lld, destroyed %lld, %lld with a geometry change, %lld list "
              "rebuilds, %lld new links; Eq. (13) over the unions (near lists made) in %lld "
              "passes\n",
              steps, created, destroyed, changed, rebuilds, new_links,
              static_cast<long long>(coupling.near_list_builds()));
  std::printf("%-32s %10s %10s %12s\n", "part (ms per step)", "median", "mean", "total (ms)");
  const auto row = [](const char* name, const std::vector<double>& s) {
    std::printf("%-32s %10.3f %10.3f %12.1f\n", name, 1e3 * median(s), 1e3 * mean(s),
                1e3 * mean(s) * static_cast<double>(s.size()));
  };
  row("input + Verlet test (wall)", input);
  row("coverage + conversions (wall)", classify);
  row("update_geometry (wall)", geometry);
  row("lists (wall)", lists);
  row("classification (wall)", wall_classification);
  row("classification (CPU)", cpu_classification);
  row("Eq. 13 (wall)", eq13);
  if (checksum) std::printf("checksum %016llx\n", static_cast<unsigned long long>(hash.value));
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "bench_classify: %s\n", e.what());
  return 1;
}
