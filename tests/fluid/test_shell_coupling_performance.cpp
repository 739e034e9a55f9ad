// ShellCoupling timings on the paper's breathing-mode geometry (docs/performance.md). Not a test:
// disabled, run explicitly with --gtest_also_run_disabled_tests --gtest_filter='*PaperGeometry*'.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "lbmlsm/fluid/fast_fluid_lattice.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"
#include "shell_test_support.hpp"

namespace lbmlsm::fluid {
namespace {

// The shell set-up of shell_test_support.hpp.
using namespace test;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

TEST(ShellCouplingPerformance, DISABLED_PaperGeometry) {
  // The paper's breathing-mode set-up: 110³ box, interface LSM nodes at integer offsets X from
  // the centre with 45 ≤ |X| < 52 (b = 45 to b + D + 2, D = 5), radial oscillation of amplitude
  // 0.2 Δx at r = 45 (period 100 steps), fast kernel, λ = λ_B = −1.
  const int steps = std::getenv("LBMLSM_BENCH_STEPS") ? std::atoi(std::getenv("LBMLSM_BENCH_STEPS")) : 100;
  const Grid grid(110, 110, 110);
  FastFluidLattice lattice(grid, 1.0, kRelax);
  const double D = 5.0;
  Motion m{Eigen::Vector3d(55.0, 55.0, 55.0)};
  const auto offsets = shell_offsets(45.0, 52.0);
  std::vector<double> x, v, f(3 * offsets.size());
  apply(m, offsets, x, v);
  using Clock = std::chrono::steady_clock;
  const auto seconds = [](Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  };
  ShellCoupling coupling(lattice, x, D, m.centre);
  auto t0 = Clock::now();
  coupling.initialize(x.data());
  auto t1 = Clock::now();
  std::printf("threads %d, interface nodes %zu, fluid nodes %lld, links %zu, candidate pairs "
              "%lld in %lld blocks of 4\n",
              omp_get_max_threads(), offsets.size(),
              static_cast<long long>(lattice.fluid_node_count()), lattice.boundary_links().size(),
              static_cast<long long>(coupling.candidate_pairs()),
              static_cast<long long>(coupling.candidate_blocks()));
  std::printf("initialize: %.3f s\n", seconds(t0, t1));
  // update_geometry on this geometry: full pass vs incremental (after one node flip).
  {
    std::vector<double> full, incr;
    for (int k = 0; k < 5; ++k) {
      t0 = Clock::now();
      lattice.update_geometry(FluidLattice::GeometryUpdate::Full);
      t1 = Clock::now();
      full.push_back(seconds(t0, t1));
      const Index node = lattice.boundary_links()[0].node;
      const MassMomentum mm = lattice.convert_to_solid(node);
      lattice.convert_to_fluid(node, mm.mass, mm.momentum / mm.mass);
      t0 = Clock::now();
      lattice.update_geometry();
      t1 = Clock::now();
      incr.push_back(seconds(t0, t1));
    }
    std::printf("update_geometry: full %.2f ms, incremental (1 node changed) %.3f ms\n",
                1e3 * median(full), 1e3 * median(incr));
  }
  std::vector<double> prep, prep_changed, prep_static, step, spread;
  std::vector<double> part[5], part_changed[5];
  std::vector<double> new_links;
  CouplingStepReport busiest;
  double busiest_seconds = 0;
  Index created = 0, destroyed = 0, rebuilds = 0, changed_steps = 0;
  // LBMLSM_BENCH_AMPLITUDE (Δx at r = 45, default 0.2): 0.45 is the filled scene's initial
  // strain 0.01, which creates and destroys fluid nodes every step.
  const double amplitude =
      (std::getenv("LBMLSM_BENCH_AMPLITUDE") ? std::atof(std::getenv("LBMLSM_BENCH_AMPLITUDE")) : 0.2) /
      45.0;
  const double w = 2 * M_PI / 100.0;
  for (int s = 0; s < steps; ++s) {
    const double t = s + 1.0;
    m.strain = amplitude * std::sin(w * t);
    m.strain_rate = amplitude * w * std::cos(w * t);
    apply(m, offsets, x, v);
    t0 = Clock::now();
    const CouplingStepReport r = coupling.prepare_step(x.data(), v.data());
    t1 = Clock::now();
    lattice.step();
    auto t2 = Clock::now();
    coupling.spread_forces(f.data());
    auto t3 = Clock::now();
    prep.push_back(seconds(t0, t1));
    auto* into = r.geometry_changed ? part_changed : part;
    into[0].push_back(r.seconds_input);
    into[1].push_back(r.seconds_classify);
    into[2].push_back(r.seconds_geometry);
    into[3].push_back(r.seconds_lists);
    into[4].push_back(r.seconds_wall_velocity);
    if (r.geometry_changed) new_links.push_back(static_cast<double>(r.new_links));
    if (r.created + r.destroyed > busiest.created + busiest.destroyed) {
      busiest = r;
      busiest_seconds = seconds(t0, t1);
    }
    (r.geometry_changed ? prep_changed : prep_static).push_back(seconds(t0, t1));
    step.push_back(seconds(t1, t2));
    spread.push_back(seconds(t2, t3));
    created += r.created;
    destroyed += r.destroyed;
    rebuilds += r.neighbour_lists_rebuilt;
    changed_steps += r.geometry_changed;
  }
  std::printf("%d steps: created %lld, destroyed %lld, steps with geometry change %lld, list rebuilds %lld\n",
              steps, static_cast<long long>(created), static_cast<long long>(destroyed),
              static_cast<long long>(changed_steps), static_cast<long long>(rebuilds));
  std::printf("median prepare_step %.2f ms (with geometry change %.2f ms over %zu, without %.2f ms over %zu)\n",
              1e3 * median(prep), prep_changed.empty() ? 0.0 : 1e3 * median(prep_changed),
              prep_changed.size(), prep_static.empty() ? 0.0 : 1e3 * median(prep_static),
              prep_static.size());
  for (auto* p : {part, part_changed}) {
    if (p[0].empty()) continue;
    std::printf("  parts (medians, steps %s geometry change): input + Verlet check %.2f ms, "
                "classification %.2f ms, update_geometry %.2f ms, lists %.2f ms, Eq. 13 %.2f ms\n",
                p == part ? "without" : "with", 1e3 * median(p[0]), 1e3 * median(p[1]),
                1e3 * median(p[2]), 1e3 * median(p[3]), 1e3 * median(p[4]));
  }
  if (!new_links.empty()) std::printf("  median new links per changed step: %.0f\n", median(new_links));
  std::printf("  busiest step: created %lld, destroyed %lld, new links %lld: prepare_step %.2f ms "
              "(classification %.2f, update_geometry %.2f, lists %.2f, Eq. 13 %.2f)\n",
              static_cast<long long>(busiest.created), static_cast<long long>(busiest.destroyed),
              static_cast<long long>(busiest.new_links), 1e3 * busiest_seconds,
              1e3 * busiest.seconds_classify, 1e3 * busiest.seconds_geometry,
              1e3 * busiest.seconds_lists, 1e3 * busiest.seconds_wall_velocity);
  std::printf("median lattice.step %.2f ms, spread_forces %.2f ms\n", 1e3 * median(step),
              1e3 * median(spread));
  // A forced full list rebuild, for reference.
  coupling.set_rebuild_every_step(true);
  t0 = Clock::now();
  coupling.prepare_step(x.data(), v.data());
  t1 = Clock::now();
  std::printf("prepare_step with a full Verlet rebuild: %.1f ms\n", 1e3 * seconds(t0, t1));
}

}  // namespace
}  // namespace lbmlsm::fluid
