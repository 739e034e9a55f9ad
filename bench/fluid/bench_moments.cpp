// bench_moments: time of one reading of the fluid's moments (FluidLattice::fluid_moments(): the
// observables' mass, momentum, kinetic energy and the guards' extremes) at paper scale, against
// the per-node pass it replaced and the memory floor of reading 19 doubles per fluid node.
//
// Scene: the filled breathing shell's fluid (R = 50, h = 10: the fluid fills the sphere of the
// inner radius b = 45, ≈ 381 k nodes) in the 118³ box of scenarios/breathing_filled.textproto;
// the rest of the box is INACTIVE. The state is random (test-like) and stepped once between the
// layouts: the pass is timed in the AA "natural" layout (after an even number of steps) and the
// "swapped" one (odd). Wall and CPU time (clock_gettime of the process: all threads) per call,
// medians over the repetitions. The machine is shared: compare the columns of one run.
#include <omp.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/common/stopwatch.hpp"
#include "lbmlsm/fluid/collision.hpp"
#include "lbmlsm/fluid/fast_fluid_lattice.hpp"

namespace {

using namespace lbmlsm::fluid;

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

/// The pass FluidModel::observables() made before issue 9 (and FluidGuards::check() its
/// twin): every node of the box in blocks of 4096, get_distributions() per FLUID node.
std::array<double, 5> per_node_pass(const FluidLattice& lattice) {
  constexpr Index kBlock = 4096;
  const Index size = lattice.grid().size();
  const auto& types = lattice.node_types();
  const Index blocks = (size + kBlock - 1) / kBlock;
  std::vector<std::array<double, 5>> partial(static_cast<std::size_t>(blocks), {0, 0, 0, 0, 0});
#pragma omp parallel for schedule(static)
  for (Index b = 0; b < blocks; ++b) {
    std::array<double, 5> sum{0, 0, 0, 0, 0};
    double f[19];
    const Index begin = b * kBlock, end = std::min(size, begin + kBlock);
    for (Index node = begin; node < end; ++node) {
      if (types[static_cast<std::size_t>(node)] != NodeType::FLUID) continue;
      lattice.get_distributions(node, f);
      double rho = 0, jx = 0, jy = 0, jz = 0;
      for (int i = 0; i < 19; ++i) {
        rho += f[i];
        jx += f[i] * D3Q19::e[static_cast<std::size_t>(i)][0];
        jy += f[i] * D3Q19::e[static_cast<std::size_t>(i)][1];
        jz += f[i] * D3Q19::e[static_cast<std::size_t>(i)][2];
      }
      sum[0] += rho, sum[1] += jx, sum[2] += jy, sum[3] += jz;
      sum[4] += 0.5 * (jx * jx + jy * jy + jz * jz) / rho;
    }
    partial[static_cast<std::size_t>(b)] = sum;
  }
  std::array<double, 5> total{0, 0, 0, 0, 0};
  for (const auto& p : partial)
    for (std::size_t k = 0; k < 5; ++k) total[k] += p[k];
  return total;
}

struct Timing {
  double wall = 0, cpu = 0;
};

template <typename F>
Timing median_time(int repetitions, F&& f) {
  std::vector<double> wall, cpu;
  f();  // warm-up
  for (int r = 0; r < repetitions; ++r) {
    const double c0 = cpu_seconds();
    lbmlsm::Stopwatch w;
    f();
    wall.push_back(w.seconds());
    cpu.push_back(cpu_seconds() - c0);
  }
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  return {wall[wall.size() / 2], cpu[cpu.size() / 2]};
}

}  // namespace

int main(int argc, char** argv) {
  int repetitions = 15;
  int n = 118;
  double b = 45.0;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--help" || arg == "-h") {
      std::printf(
          "Usage: bench_moments [--repetitions R] [--box N] [--radius B]\n\n"
          "Times one reading of the fluid's moments at paper scale (the fluid sphere of radius 45\n"
          "in a 118^3 box, about 381 k fluid nodes) in both AA layouts: the per-node pass the\n"
          "observables and guards used before issue 9 (get_distributions() per node over the\n"
          "box), the reference pass (FluidLattice::reference_fluid_moments(), serial) and the\n"
          "kernel's pass (FastFluidLattice::fluid_moments()), median wall and CPU milliseconds\n"
          "of R calls (default 15), on OMP_NUM_THREADS threads. --box N --radius B: the sphere\n"
          "of radius B in an N^3 box instead (a small one stays in the caches: the arithmetic\n"
          "alone).\n");
      return 0;
    }
    if (arg == "--repetitions" && a + 1 < argc) {
      repetitions = std::stoi(argv[++a]);
      LBMLSM_CHECK(repetitions >= 1, "--repetitions must be >= 1");
    } else if (arg == "--box" && a + 1 < argc) {
      n = std::stoi(argv[++a]);
      LBMLSM_CHECK(n >= 4, "--box must be >= 4");
    } else if (arg == "--radius" && a + 1 < argc) {
      b = std::stod(argv[++a]);
      LBMLSM_CHECK(b > 1 && 2 * b < n, "--radius must lie in (1, box / 2)");
    } else {
      std::fprintf(stderr, "bench_moments: unknown argument '%s' (see --help)\n", arg.c_str());
      return 2;
    }
  }
  const double c = 0.5 * (n - 1);
  const Grid grid(n, n, n);
  FastFluidLattice lattice(grid, 1.0, RelaxationParameters{-1.0, -1.0});
  for (Index node = 0; node < grid.size(); ++node) {
    const auto x = grid.coordinates(node);
    const double r2 = (x[0] - c) * (x[0] - c) + (x[1] - c) * (x[1] - c) + (x[2] - c) * (x[2] - c);
    if (r2 > b * b) lattice.set_node_type(node, NodeType::INACTIVE);
  }
  lattice.update_geometry();
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (Index node = 0; node < grid.size(); ++node) {
    if (lattice.node_type(node) != NodeType::FLUID) continue;
    double f[19];
    equilibrium(1.0 + 0.01 * u(rng), Eigen::Vector3d(0.01 * u(rng), 0.01 * u(rng), 0.01 * u(rng)), f);
    lattice.set_distributions(node, f);
  }
  std::printf("bench_moments: %lld fluid nodes in a %d^3 box, %d threads, %d repetitions\n",
              static_cast<long long>(lattice.fluid_node_count()), n, omp_get_max_threads(),
              repetitions);
  std::printf("%-9s %-34s %10s %10s\n", "layout", "pass", "wall ms", "cpu ms");
  volatile double sink = 0;
  for (int layout = 0; layout < 2; ++layout) {
    const char* name = lattice.swapped_layout() ? "swapped" : "natural";
    const Timing old_pass = median_time(repetitions, [&] { sink = sink + per_node_pass(lattice)[0]; });
    const Timing reference = median_time(repetitions, [&] { sink = sink + lattice.reference_fluid_moments().mass; });
    const Timing fast = median_time(repetitions, [&] { sink = sink + lattice.fluid_moments().mass; });
    std::printf("%-9s %-34s %10.3f %10.3f\n", name, "per-node pass (before issue 9)", 1e3 * old_pass.wall, 1e3 * old_pass.cpu);
    std::printf("%-9s %-34s %10.3f %10.3f\n", name, "reference_fluid_moments (serial)", 1e3 * reference.wall, 1e3 * reference.cpu);
    std::printf("%-9s %-34s %10.3f %10.3f\n", name, "fluid_moments (segments)", 1e3 * fast.wall, 1e3 * fast.cpu);
    lattice.step();
  }
  // The other per-step passes of the observables, for scale: the mean link radius (a serial sum
  // over the boundary links, FluidModel::observables()).
  const auto& links = lattice.boundary_links();
  const Eigen::Vector3d centre(c, c, c);
  const Timing radius = median_time(repetitions, [&] {
    double sum = 0;
    for (const auto& link : links) sum += (link.midpoint - centre).norm();
    sink = sink + sum;
  });
  std::printf("%-9s %-34s %10.3f %10.3f   (%zu links)\n", "-", "mean link radius (serial)",
              1e3 * radius.wall, 1e3 * radius.cpu, links.size());
  return 0;
}
