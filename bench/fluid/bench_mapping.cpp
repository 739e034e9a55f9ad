// bench_mapping: the fluid–solid mapping of the paper-scale shell (Eqs. 13 and 16, Sec. II C)
// with each implementation of ShellCoupling (MappingPath), timed in one
// process in alternating order, and the differences of their results.
//
// Geometry (as ShellCouplingPerformance.DISABLED_PaperGeometry): 110³ box, interface LSM nodes
// at the integer offsets X from the centre with 45 ≤ |X| < 52, D = 5, radial oscillation of
// amplitude 0.2 Δx at r = 45 (period 100 steps). Every set-up has its own lattice with the same
// node types (same positions); only the reference set-up's lattice is stepped, and its link
// forces F̄_b are copied to the others before Eq. (16), so all Eq. (16) passes spread the same
// forces. Times are process CPU seconds (both threads; run with OMP_WAIT_POLICY=passive so that
// waiting threads do not count) and wall seconds, medians over the steps; the machine may be
// shared, so compare the set-ups of one run, not runs.
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <memory>
#include <string>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/fluid/fast_fluid_lattice.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"
#include "mapping_limits.hpp"

namespace {

using namespace lbmlsm::fluid;

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

struct Setup {
  std::string name;
  MappingPath path;
  std::unique_ptr<FastFluidLattice> lattice;
  std::unique_ptr<ShellCoupling> coupling;
  std::vector<double> forces;
  std::vector<double> cpu13, wall13, cpu16, wall16, cpu_classify, wall_classify;
};

void usage() {
  std::printf(
      "usage: bench_mapping [--steps N] [--radius R] [--skin S] [--setups LIST] [--limits]\n"
      "  Times Eq. (13) (prepare_step) and Eq. (16) (spread_forces) of ShellCoupling for each\n"
      "  set-up in alternating order on the paper-scale breathing shell, and prints the largest\n"
      "  differences of the wall velocities and node forces from the reference path.\n"
      "  --steps N    coupling steps (default 20)\n"
      "  --radius R   inner radius of the shell (default 45, the paper's; box 2R + 20)\n"
      "  --skin S     Verlet skin of the candidate lists (default 1, as the fluid process)\n"
      "  --setups S   comma-separated of reference, fast, pernode (default all three; the first\n"
      "               is the one the others are compared with)\n"
      "  --limits     then time the PerNode kernels on one thread over bricks in L1 and\n"
      "               streamed, and one 8-lane IEEE division (the floor of every evaluation),\n"
      "               and end with `mapping: <ms> ms per step; limit <ms> ms; ratio <x>`\n"
      "               (the pernode set-up's Eqs. 13 + 16 against evaluations x division / threads)\n"
      "  Run with OMP_WAIT_POLICY=passive OMP_NUM_THREADS=2.\n");
}

}  // namespace

int main(int argc, char** argv) try {
  int steps = 20;
  double radius = 45.0;
  double skin = 1.0;
  std::string setups = "reference,fast,pernode";
  bool limits = false;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--help" || arg == "-h") {
      usage();
      return 0;
    } else if (arg == "--steps" && a + 1 < argc) {
      steps = std::atoi(argv[++a]);
    } else if (arg == "--radius" && a + 1 < argc) {
      radius = std::atof(argv[++a]);
    } else if (arg == "--skin" && a + 1 < argc) {
      skin = std::atof(argv[++a]);
    } else if (arg == "--setups" && a + 1 < argc) {
      setups = argv[++a];
    } else if (arg == "--limits") {
      limits = true;
    } else {
      std::fprintf(stderr, "bench_mapping: unknown argument '%s' (see --help)\n", arg.c_str());
      return 2;
    }
  }
  LBMLSM_CHECK(steps >= 1 && radius >= 8.0 && skin > 0.0,
               "bench_mapping: need --steps >= 1, --radius >= 8, --skin > 0");
  const double D = 5.0;
  const int box = static_cast<int>(std::ceil(2.0 * radius)) + 20;
  const Eigen::Vector3d centre = Eigen::Vector3d::Constant(0.5 * box);
  std::vector<Eigen::Vector3d> offsets;
  const int m = static_cast<int>(std::ceil(radius + D + 2.0));
  for (int z = -m; z <= m; ++z)
    for (int y = -m; y <= m; ++y)
      for (int x = -m; x <= m; ++x) {
        const double r = std::sqrt(double(x * x + y * y + z * z));
        if (r >= radius && r < radius + D + 2.0) offsets.emplace_back(x, y, z);
      }
  const auto positions = [&](double strain, double rate, std::vector<double>& x,
                             std::vector<double>& v) {
    x.resize(3 * offsets.size());
    v.resize(3 * offsets.size());
    for (std::size_t j = 0; j < offsets.size(); ++j)
      for (int c = 0; c < 3; ++c) {
        x[3 * j + c] = centre[c] + offsets[j][c] * (1.0 + strain);
        v[3 * j + c] = offsets[j][c] * rate;
      }
  };
  std::vector<double> x, v;
  positions(0.0, 0.0, x, v);

  std::vector<Setup> all;
  std::size_t begin = 0;
  while (begin <= setups.size()) {
    const std::size_t end = std::min(setups.find(',', begin), setups.size());
    const std::string name = setups.substr(begin, end - begin);
    begin = end + 1;
    Setup s;
    s.name = name;
    if (name == "reference") {
      s.path = MappingPath::Reference;
    } else if (name == "fast") {
      s.path = MappingPath::Fast;
    } else if (name == "pernode") {
      s.path = MappingPath::PerNode;
    } else {
      std::fprintf(stderr, "bench_mapping: unknown set-up '%s' (reference, fast, pernode)\n",
                   name.c_str());
      return 2;
    }
    const Grid grid(box, box, box);
    s.lattice = std::make_unique<FastFluidLattice>(grid, 1.0, RelaxationParameters{-1.0, -1.0});
    s.coupling = std::make_unique<ShellCoupling>(*s.lattice, x, D, centre, skin);
    s.coupling->set_mapping(s.path);
    const double t0 = omp_get_wtime();
    s.coupling->initialize(x.data());
    std::printf("%-9s: initialize %.2f s, links %zu, candidate pairs %lld, blocks %lld, "
                "evaluated blocks %lld, link groups %lld\n",
                name.c_str(), omp_get_wtime() - t0, s.lattice->boundary_links().size(),
                static_cast<long long>(s.coupling->candidate_pairs()),
                static_cast<long long>(s.coupling->candidate_blocks()),
                static_cast<long long>(s.coupling->evaluated_blocks()),
                static_cast<long long>(s.coupling->link_groups()));
    s.forces.resize(3 * offsets.size());
    all.push_back(std::move(s));
  }
  std::printf("threads %d, interface nodes %zu, fluid nodes %lld, box %d^3, D = %.1f\n",
              omp_get_max_threads(), offsets.size(),
              static_cast<long long>(all[0].lattice->fluid_node_count()), box, D);

  const double amplitude = 0.2 / radius, w = 2 * M_PI / 100.0;
  std::vector<double> dv(all.size(), 0.0), df(all.size(), 0.0), evaluated(all.size(), 0.0),
      scattered(all.size(), 0.0);
  std::vector<double> lattice_wall;
  long long geometry_changes = 0, rebuilds = 0, new_links = 0;
  for (int step = 0; step < steps; ++step) {
    const double t = step + 1.0;
    positions(amplitude * std::sin(w * t), amplitude * w * std::cos(w * t), x, v);
    // Alternating order: set-up k goes at position (k + step) mod n.
    const std::size_t n = all.size();
    for (std::size_t q = 0; q < n; ++q) {
      Setup& s = all[(q + static_cast<std::size_t>(step)) % n];
      const double c0 = cpu_seconds(), w0 = omp_get_wtime();
      const CouplingStepReport r = s.coupling->prepare_step(x.data(), v.data());
      const double c1 = cpu_seconds(), w1 = omp_get_wtime();
      // Eq. (13) is the last part of prepare_step(): its CPU share by its wall share.
      const double share = r.seconds_wall_velocity / std::max(w1 - w0, 1e-12);
      s.cpu13.push_back((c1 - c0) * share);
      s.wall13.push_back(r.seconds_wall_velocity);
      s.cpu_classify.push_back((c1 - c0) * (1.0 - share));
      s.wall_classify.push_back(w1 - w0 - r.seconds_wall_velocity);
      evaluated[(q + static_cast<std::size_t>(step)) % n] =
          static_cast<double>(s.coupling->evaluated_blocks() * s.coupling->block_lanes());
      if (q == 0) {
        geometry_changes += r.geometry_changed ? 1 : 0;
        rebuilds += r.neighbour_lists_rebuilt ? 1 : 0;
        new_links += r.new_links;
      }
    }
    const double l0 = omp_get_wtime();
    all[0].lattice->step();
    lattice_wall.push_back(omp_get_wtime() - l0);
    const auto& ref_links = all[0].lattice->boundary_links();
    for (std::size_t k = 1; k < n; ++k) {
      auto& links = all[k].lattice->boundary_links();
      LBMLSM_CHECK(links.size() == ref_links.size(), "bench_mapping: link sets differ");
      for (std::size_t b = 0; b < links.size(); ++b) links[b].force = ref_links[b].force;
    }
    for (std::size_t q = 0; q < n; ++q) {
      Setup& s = all[(q + static_cast<std::size_t>(step)) % n];
      const double c0 = cpu_seconds(), w0 = omp_get_wtime();
      s.coupling->spread_forces(s.forces.data());
      s.cpu16.push_back(cpu_seconds() - c0);
      s.wall16.push_back(omp_get_wtime() - w0);
      scattered[(q + static_cast<std::size_t>(step)) % n] =
          static_cast<double>(s.coupling->scattered_blocks() * s.coupling->block_lanes());
    }
    // Differences from the first set-up, relative to the largest magnitude.
    double vmax = 0.0, fmax = 0.0;
    for (const auto& l : ref_links) vmax = std::max(vmax, l.wall_velocity.cwiseAbs().maxCoeff());
    for (double f : all[0].forces) fmax = std::max(fmax, std::abs(f));
    for (std::size_t k = 1; k < n; ++k) {
      const auto& links = all[k].lattice->boundary_links();
      for (std::size_t b = 0; b < links.size(); ++b)
        dv[k] = std::max(dv[k], (links[b].wall_velocity - ref_links[b].wall_velocity)
                                        .cwiseAbs()
                                        .maxCoeff() /
                                    vmax);
      for (std::size_t j = 0; j < all[k].forces.size(); ++j)
        df[k] = std::max(df[k], std::abs(all[k].forces[j] - all[0].forces[j]) / fmax);
    }
  }
  std::printf("median lattice.step %.2f ms (wall); %d steps: %lld with a geometry change, %lld list "
              "rebuilds, %lld new links\n",
              1e3 * median(lattice_wall), steps, geometry_changes, rebuilds, new_links);
  std::printf("%-9s %12s %12s %12s %12s %12s %12s %10s %10s %12s %12s\n", "set-up", "Eq13 cpu ms",
              "Eq13 wall ms", "Eq16 cpu ms", "Eq16 wall ms", "rest cpu ms", "rest wall ms",
              "Eq13 lanes", "Eq16 lanes", "max dv/vmax", "max dF/Fmax");
  for (std::size_t k = 0; k < all.size(); ++k) {
    const Setup& s = all[k];
    std::printf("%-9s %12.2f %12.2f %12.2f %12.2f %12.2f %12.2f %10.3g %10.3g %12.2e %12.2e\n",
                s.name.c_str(), 1e3 * median(s.cpu13), 1e3 * median(s.wall13),
                1e3 * median(s.cpu16), 1e3 * median(s.wall16), 1e3 * median(s.cpu_classify),
                1e3 * median(s.wall_classify), evaluated[k], scattered[k], dv[k], df[k]);
  }
  for (const Setup& s : all)
    if (s.path == MappingPath::PerNode)
      std::printf("%s: Eq. (13) ran over the unions (made the near lists) in %lld of %d passes\n",
                  s.name.c_str(), static_cast<long long>(s.coupling->near_list_builds()),
                  steps + 1);
  // Per-step ratios (the set-ups of one step ran within a second of each other).
  for (std::size_t k = 1; k < all.size(); ++k) {
    std::vector<double> r13, r16;
    for (std::size_t q = 0; q < all[k].cpu13.size(); ++q) {
      r13.push_back(all[k].cpu13[q] / all[0].cpu13[q]);
      r16.push_back(all[k].cpu16[q] / all[0].cpu16[q]);
    }
    std::printf("%s / %s, median of per-step CPU ratios: Eq13 %.3f, Eq16 %.3f\n",
                all[k].name.c_str(), all[0].name.c_str(), median(r13), median(r16));
  }
  if (limits) {
    const auto it = std::find_if(all.begin(), all.end(),
                                 [](const Setup& s) { return s.path == MappingPath::PerNode; });
    LBMLSM_CHECK(it != all.end(), "bench_mapping: --limits needs the pernode set-up");
    const std::size_t k = static_cast<std::size_t>(it - all.begin());
    const bench::MappingLimits m = bench::measure_mapping_limits(it->lattice->boundary_links(), D);
    bench::print_mapping_limits(m, evaluated[k] / it->coupling->block_lanes(),
                                scattered[k] / it->coupling->block_lanes(),
                                1e3 * median(it->cpu13), 1e3 * median(it->cpu16),
                                1e3 * median(it->wall13), 1e3 * median(it->wall16),
                                omp_get_max_threads());
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "bench_mapping: %s\n", e.what());
  return 1;
}
