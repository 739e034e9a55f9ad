// bench_solid: spring updates per second of lbmlsm::solid on the paper's elastic shell
// (Buxton et al. 2005, Sec. III A: R = 50, h = 10, E = 67.5, ρ_s = 11.25).
//
// One "spring update" is one {100}/{110} spring evaluated in one LSM (velocity Verlet) step:
// bond_count() × substeps per coupling step (the plane-sweep kernel evaluates each spring once;
// the reference gather kernel evaluates it from both ends). One "node update" is one node
// advanced by one LSM step. Timings are wall clock (std::chrono), median of the repetitions
// after one untimed warm-up repetition.
//
// Machine limits measured in the same run, on the same threads:
//  - state stream: the fused step must at least read r, v, F_ext and write r, v once per LSM
//    step (15 doubles per node); the same in-place update without any spring force, timed over
//    arrays of the network's size, is the memory floor of one LSM step.
//  - bond arithmetic: the bond formula of Eq. (9) (3 differences, |d|², sqrt, division, 6
//    multiply-adds into both ends) on L1-resident runs of 64 bonds, i.e. without memory or
//    run-boundary cost: bond_count() evaluations at that rate are the arithmetic floor.
#include <fcntl.h>
#include <omp.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <ctime>
#include <string>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/solid/lattice_spring_solver.hpp"
#include "lbmlsm/solid/shell_lattice.hpp"
#include "lbmlsm/solid/solid_guards.hpp"
#include "lbmlsm/solid/surface_correction.hpp"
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
  int membrane = 0;  // 1: shell.surface_correction = MEMBRANE (surface_correction.hpp)
  int stability_check = 0;  // 1: check_stability's Lanczos estimate (minutes on a busy machine)
  int coupled = 0;  // 1: only the solid's part of a coupled step (coupled_step())
  double young = 67.5;
};

void usage(const char* argv0) {
  std::printf(
      "usage: %s [--threads N] [--radius R] [--thickness H] [--steps N] [--repetitions N]\n"
      "          [--substeps N] [--membrane 0|1] [--stability-check 0|1] [--coupled 0|1]\n"
      "          [--young E]\n"
      "Times the lattice spring solver (velocity Verlet, paper Eq. 11) on a spherical shell\n"
      "with E = 67.5, rho_s = 11.25 (paper Sec. III A).\n"
      "  --threads N      OpenMP threads (default: OpenMP default)\n"
      "  --radius R       shell middle radius (default 50)\n"
      "  --thickness H    shell thickness (default 10)\n"
      "  --steps N        coupling steps per timed repetition (default 20)\n"
      "  --repetitions N  timed repetitions, >= 3 (default 5); the median is reported\n"
      "  --substeps N     LSM substeps per coupling step (default 0 = chosen for stability)\n"
      "  --membrane 0|1   1: the membrane surface correction (scaled springs; default 0)\n"
      "  --stability-check 0|1\n"
      "                   1: choose/check the substeps as solid_solver does (check_stability:\n"
      "                   Lanczos estimate of omega_max, ~1-2 min at R = 50 on a loaded\n"
      "                   machine); 0 (default): from the rigorous bound min(Gershgorin,\n"
      "                   12k/M), which is what decides for the paper's shell anyway\n"
      "  --coupled 0|1    1: only the solid's part of a coupled step, as solid_solver does it\n"
      "                   (forces in from a shared file mapping, advance() with the energy and\n"
      "                   the interface r, v into a shared mapping, observables), with the\n"
      "                   caches flushed between steps as the fluid's step does; CPU time per\n"
      "                   part (use --young 1.5625: the filled scene's shell, 1 substep)\n"
      "  --young E        Young's modulus (default 67.5, the in-vacuo scene)\n",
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
                       arg == "--steps" || arg == "--repetitions" || arg == "--substeps" ||
                       arg == "--membrane" || arg == "--stability-check" ||
                       arg == "--coupled" || arg == "--young";
    LBMLSM_CHECK(known, "unknown option " << arg << " (see --help)");
    if (arg == "--radius") {
      o.radius = v;
    } else if (arg == "--thickness") {
      o.thickness = v;
    } else if (arg == "--young") {
      o.young = v;
    } else {
      LBMLSM_CHECK(integral, "option " << arg << ": '" << value << "' is not an integer");
      if (arg == "--threads") {
        o.threads = static_cast<int>(v);
      } else if (arg == "--steps") {
        o.steps = static_cast<int>(v);
      } else if (arg == "--repetitions") {
        o.repetitions = static_cast<int>(v);
      } else if (arg == "--stability-check") {
        LBMLSM_CHECK(v == 0 || v == 1, "--stability-check " << v << " must be 0 or 1");
        o.stability_check = static_cast<int>(v);
      } else if (arg == "--coupled") {
        LBMLSM_CHECK(v == 0 || v == 1, "--coupled " << v << " must be 0 or 1");
        o.coupled = static_cast<int>(v);
      } else if (arg == "--membrane") {
        LBMLSM_CHECK(v == 0 || v == 1, "--membrane " << v << " must be 0 or 1");
        o.membrane = static_cast<int>(v);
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

// CPU time of the whole process (all threads), seconds: unlike wall time it does not count the
// time slices other processes take on a loaded machine.
double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Cost {
  double wall, cpu;  // seconds: best repetition of each (after one warm-up)
};

// On a loaded machine the best repetition is the one least disturbed, the right estimate of a
// machine limit; CPU time divided by the thread count is the wall time of a quiet machine if the
// threads are balanced (OMP_WAIT_POLICY=passive: waiting threads sleep and use no CPU).
template <class F>
Cost min_seconds(int repetitions, F&& f) {
  Cost best{1e300, 1e300};
  for (int rep = 0; rep <= repetitions; ++rep) {  // rep 0: warm-up
    const Clock::time_point t0 = Clock::now();
    const double c0 = cpu_seconds();
    f();
    const double cpu = cpu_seconds() - c0;
    if (rep > 0) best = Cost{std::min(best.wall, seconds_since(t0)), std::min(best.cpu, cpu)};
  }
  return best;
}

struct KernelTimes {
  Cost sweep, reference;  // per force evaluation
};

KernelTimes time_kernels(const lbmlsm::solid::LatticeSpringSolver& solver, int repetitions) {
  lbmlsm::solid::NodeArrays f;
  const auto& net = solver.network();
  const auto& x = solver.positions();
  KernelTimes k;
  k.sweep = min_seconds(repetitions, [&] {
    for (int i = 0; i < 10; ++i) net.compute_spring_forces(x, f);
  });
  k.reference = min_seconds(repetitions, [&] {
    for (int i = 0; i < 10; ++i) net.reference_spring_forces(x, f);
  });
  for (Cost* c : {&k.sweep, &k.reference}) c->wall /= 10.0, c->cpu /= 10.0;
  return k;
}

constexpr int kRun = 32;  // about the mean bond-run length of the paper's shell (21)

// `runs` runs of kRun bonds of Eq. (9) on L1-resident data (r_i, r_j, F_i, F_j: 12 arrays of kRun
// doubles in `buffer`, staggered by 64 bytes so that they do not alias in the cache).
[[gnu::noinline]] double bond_formula_runs(long long runs, double* buffer) {
  double* __restrict xi = buffer;
  double* __restrict yi = xi + kRun + 8;
  double* __restrict zi = yi + kRun + 8;
  double* __restrict xj = zi + kRun + 8;
  double* __restrict yj = xj + kRun + 8;
  double* __restrict zj = yj + kRun + 8;
  double* __restrict fix = zj + kRun + 8;
  double* __restrict fiy = fix + kRun + 8;
  double* __restrict fiz = fiy + kRun + 8;
  double* __restrict fjx = fiz + kRun + 8;
  double* __restrict fjy = fjx + kRun + 8;
  double* __restrict fjz = fjy + kRun + 8;
  const double k = 27.0;
  for (long long r = 0; r < runs; ++r) {
    const double r0 = (r & 1) ? 1.0 : 1.4142135623730951;
#pragma omp simd
    for (int l = 0; l < kRun; ++l) {
      const double dx = xj[l] - xi[l];
      const double dy = yj[l] - yi[l];
      const double dz = zj[l] - zi[l];
      const double c = k * (1.0 - r0 / std::sqrt(dx * dx + dy * dy + dz * dz + 1e-300));
      fix[l] += c * dx, fiy[l] += c * dy, fiz[l] += c * dz;
      fjx[l] -= c * dx, fjy[l] -= c * dy, fjz[l] -= c * dz;
    }
  }
  return fix[0] + fjz[kRun - 1];
}

// The solid process's work per coupling step outside the LSM steps (solid_process.cpp's loop,
// a coupled scene with observables every step): copying the fluid forces into the external
// forces (SolidGuards::load_forces, with its per-step guard), gathering the interface nodes'
// positions and velocities into the reply, the observables (centre of mass, mean velocity,
// kinetic and elastic energy, mean radial displacement) and the full guard check (every
// SolidGuards::kDefaultCheckEvery steps, amortised). Interface nodes: those within
// R - h/2 + cutoff + 2 of the centre (solid_process.cpp), cutoff 5 as the filled scene.
// Since the elastic energy and the interface gather come from the last LSM sweep
// (LatticeSpringSolver::advance(true, r, v)), the step's own cost of those is measured as the
// difference of advance() with and without them (`outputs`), and the observables without the
// bond pass (`observables_kept`); `gather` and `observables` are the separate passes they replace.
struct Overhead {
  Cost load_forces, gather, observables, check;  // per coupling step
  Cost advance_plain, advance_outputs, observables_kept;
  std::size_t interface_nodes = 0;
};

/// The interface nodes of solid_process.cpp: reference positions within R - h/2 + cutoff + 2 of
/// the centre, cutoff 5 as the filled scene.
std::vector<std::int64_t> interface_ids(const lbmlsm::solid::LatticeSpringSolver& solver, const Options& o,
                                        const Eigen::Vector3d& center) {
  const lbmlsm::solid::NodeArrays& X = solver.network().reference_positions();
  const double reach = o.radius - 0.5 * o.thickness + 5.0 + 2.0;
  std::vector<std::int64_t> ids;
  for (std::size_t i = 0; i < X.size(); ++i) {
    const Eigen::Vector3d d = Eigen::Vector3d(X.x[i], X.y[i], X.z[i]) - center;
    if (d.norm() <= reach) ids.push_back(static_cast<std::int64_t>(i));
  }
  return ids;
}

Overhead measure_overhead(lbmlsm::solid::LatticeSpringSolver& solver, const Options& o,
                          const Eigen::Vector3d& center) {
  using namespace lbmlsm::solid;
  const std::vector<std::int64_t> ids = interface_ids(solver, o, center);
  Overhead h;
  h.interface_nodes = ids.size();
  std::vector<double> forces(3 * ids.size(), 1e-9), reply(6 * ids.size());
  SolidGuards guards(solver, ids);
  guards.reset(0);
  NodeArrays& external = solver.external_forces();
  std::int64_t step = 1;
  h.load_forces = min_seconds(o.repetitions, [&] {
    for (int i = 0; i < 10; ++i) guards.load_forces(step++, forces.data(), external);
  });
  const NodeArrays& x = solver.positions();
  const NodeArrays& v = solver.velocities();
  h.gather = min_seconds(o.repetitions, [&] {
    for (int it = 0; it < 10; ++it) {
      double* d = reply.data();
      for (std::size_t k = 0; k < ids.size(); ++k) {
        const auto i = static_cast<std::size_t>(ids[k]);
        d[3 * k] = x.x[i], d[3 * k + 1] = x.y[i], d[3 * k + 2] = x.z[i];
      }
      d += 3 * ids.size();
      for (std::size_t k = 0; k < ids.size(); ++k) {
        const auto i = static_cast<std::size_t>(ids[k]);
        d[3 * k] = v.x[i], d[3 * k + 1] = v.y[i], d[3 * k + 2] = v.z[i];
      }
    }
  });
  double sink = 0.0;
  h.observables = min_seconds(o.repetitions, [&] {
    for (int i = 0; i < 10; ++i) sink += solver.observables(center).elastic_energy;
  });
  h.check = min_seconds(o.repetitions, [&] { guards.after_step(0, true); });
  // The fused outputs, alternated with the plain step so that both see the same machine.
  solver.set_gathered_nodes(ids);
  std::vector<double> gx(3 * ids.size()), gv(3 * ids.size());
  h.advance_plain = h.advance_outputs = h.observables_kept = Cost{1e300, 1e300};
  for (int rep = 0; rep < o.repetitions; ++rep) {
    const auto keep_min = [](Cost& best, const Cost& c) {
      best = Cost{std::min(best.wall, c.wall), std::min(best.cpu, c.cpu)};
    };
    keep_min(h.advance_plain, min_seconds(3, [&] { solver.advance(); }));
    keep_min(h.advance_outputs, min_seconds(3, [&] { solver.advance(true, gx.data(), gv.data()); }));
    keep_min(h.observables_kept,
             min_seconds(3, [&] { sink += solver.observables(center).elastic_energy; }));
  }
  if (sink == 12345.0 || reply[0] == 12345.0) std::printf(" ");  // keeps the results alive
  for (Cost* c : {&h.load_forces, &h.gather, &h.observables}) c->wall /= 10.0, c->cpu /= 10.0;
  if (gx[0] == 12345.0) std::printf(" ");
  const double every = SolidGuards::kDefaultCheckEvery;
  h.check.wall /= every, h.check.cpu /= every;
  return h;
}

struct Limits {
  Cost stream, arithmetic;  // per LSM step of the network
};

Limits measure_limits(std::size_t nodes, std::size_t bonds, int repetitions) {
  Limits lim;
  {
    // r += vΔt; v += F_ext c: reads 9 and writes 6 arrays of `nodes` doubles, in place.
    std::array<std::vector<double>, 9> a;
    for (auto& v : a) v.assign(nodes + 64 * (&v - a.data()), 1e-3);  // staggered sizes
    std::array<double*, 9> p;
    for (int c = 0; c < 9; ++c) p[c] = a[c].data();
    const long long n = static_cast<long long>(nodes);
    lim.stream = min_seconds(repetitions, [&] {
      for (int it = 0; it < 10; ++it) {
#pragma omp parallel for schedule(static)
        for (long long i = 0; i < n; ++i) {
          for (int c = 0; c < 3; ++c) {
            p[3 + c][i] += p[6 + c][i] * 1e-3;
            p[c][i] += p[3 + c][i] * 0.25;
          }
        }
      }
    });
    lim.stream.wall /= 10.0, lim.stream.cpu /= 10.0;
  }
  {
    // The bond formula of Eq. (9) on runs of kRun bonds in L1, both ends updated.
    const long long runs = static_cast<long long>((bonds + kRun - 1) / kRun);
    double sink = 0.0;
    lim.arithmetic = min_seconds(repetitions, [&] {
#pragma omp parallel reduction(+ : sink)
      {
        const int threads = omp_get_num_threads(), t = omp_get_thread_num();
        std::vector<double> buffer(12 * kRun + 64 * 8);
        for (std::size_t l = 0; l < buffer.size(); ++l) buffer[l] = 1.0 + 0.37 * (l % 11);
        const long long share = (runs + threads - 1) / threads;
        const long long mine = std::max(0LL, std::min(runs, (t + 1) * share) - t * share);
        for (int it = 0; it < 10; ++it) sink += bond_formula_runs(mine, buffer.data());
      }
    });
    lim.arithmetic.wall /= 10.0, lim.arithmetic.cpu /= 10.0;
    if (sink == 12345.0) std::printf(" ");  // keeps the result alive
  }
  return lim;
}

// The substeps without the Lanczos estimate: omega_max from the rigorous bound alone (the smaller
// of Gershgorin and 12 k_max/M, SpringNetwork), the automatic choice or the Verlet check
// omega_max dt < 2 as check_stability() makes them. check_stability() takes the smaller of this
// bound and 1.02 x the estimate, so this omega_max is never below its, and at paper scale (where
// the estimate is within 2 % of the bound) it is the same.
lbmlsm::solid::StabilityReport bound_stability(const lbmlsm::solid::SpringNetwork& network,
                                               int substeps) {
  using namespace lbmlsm::solid;
  StabilityReport r{};
  const double bound =
      std::min(network.gershgorin_max_eigenvalue(), network.lattice_max_eigenvalue());
  r.omega_max = r.omega_max_bound = std::sqrt(std::max(bound, 0.0));
  r.omega_max_estimate = std::numeric_limits<double>::quiet_NaN();  // not computed
  r.stability_limit_dt = 2.0 / r.omega_max;
  r.substeps = substeps > 0 ? substeps : choose_substeps(r.omega_max, 1.0);
  r.lsm_time_step = 1.0 / r.substeps;
  LBMLSM_CHECK(r.omega_max * r.lsm_time_step < 2.0,
               "--substeps " << substeps << ": omega_max dt = " << r.omega_max * r.lsm_time_step
                             << " >= 2 (velocity Verlet is unstable)");
  return r;
}


// --coupled 1: the solid's part of one coupled step as solid_solver's loop does it
// (solid_process.cpp), with the filled scene's interface (the nodes within R - h/2 + 5 + 2):
// the fluid forces read from a MAP_SHARED file mapping in a /tmp directory (as the run's
// shared-memory segments, shared_segment.cpp) after the participant's finite check, the
// forces in (SolidGuards::load_forces), advance() with the elastic energy and the interface
// r, v written into the next bank of a second shared mapping, the guards' every-100-steps check
// and the observables. Between steps both threads stream over 128 MB, so each step starts
// with the caches as cold as after the fluid's step. CPU time of the process per part.
struct MappedFile {
  explicit MappedFile(std::size_t bytes) : size(bytes) {
    char dir_template[] = "/tmp/bench_solid-XXXXXX";
    const char* dir = mkdtemp(dir_template);
    LBMLSM_CHECK(dir != nullptr, "mkdtemp failed");
    const std::string path = std::string(dir) + "/segment.shm";
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_EXCL, 0600);
    LBMLSM_CHECK(fd >= 0 && ::posix_fallocate(fd, 0, static_cast<off_t>(bytes)) == 0,
                 "cannot create " << path);
    void* p = ::mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    ::close(fd);
    ::unlink(path.c_str());
    ::rmdir(dir);
    LBMLSM_CHECK(p != MAP_FAILED, "cannot map " << path);
    data = static_cast<double*>(p);
  }
  ~MappedFile() { ::munmap(data, size); }
  std::size_t size;
  double* data = nullptr;
};

int coupled_step(lbmlsm::solid::LatticeSpringSolver& solver, const Options& o,
                 const Eigen::Vector3d& center) {
  using namespace lbmlsm::solid;
  const std::vector<std::int64_t> ids = interface_ids(solver, o, center);
  const std::size_t m = ids.size();
  solver.set_gathered_nodes(ids);
  MappedFile forces_file(((3 * m * 8) / 4096 + 1) * 4096);
  MappedFile frames_file(((12 * m * 8) / 4096 + 1) * 4096);  // 2 banks of r and v
  double* forces = forces_file.data;
  for (std::size_t k = 0; k < 3 * m; ++k) forces[k] = 1e-5 * std::sin(0.001 * static_cast<double>(k));
  SolidGuards guards(solver, ids);
  guards.reset(0);
  std::vector<double> flush(16u << 20);  // 128 MB
  double sink = 0.0;
  enum { kFinite, kForces, kLsm, kGuards, kObservables, kParts };
  const char* names[kParts] = {"finite check", "forces in", "LSM step", "guards", "observables"};
  std::vector<std::array<double, kParts>> reps;
  std::int64_t step = 0;
  for (int rep = 0; rep <= o.repetitions; ++rep) {  // rep 0: warm-up
    std::array<double, kParts> cpu{};
    for (int s = 0; s < o.steps; ++s) {
      ++step;
      const long long nf = static_cast<long long>(flush.size());
#pragma omp parallel for schedule(static)
      for (long long i = 0; i < nf; ++i) flush[i] = flush[i] * 0.5 + 1.0;
      double c = cpu_seconds();
      const auto lap = [&](int part) {
        const double now = cpu_seconds();
        cpu[part] += now - c;
        c = now;
      };
      bool finite = true;
      for (std::size_t k = 0; k < 3 * m; ++k) finite = finite && std::isfinite(forces[k]);
      LBMLSM_CHECK(finite, "non-finite force");
      lap(kFinite);
      guards.load_forces(step, forces, solver.external_forces());
      lap(kForces);
      double* bank = frames_file.data + (step % 2) * 6 * m;
      solver.advance(true, bank, bank + 3 * m);
      lap(kLsm);
      guards.after_step(step, false);
      lap(kGuards);
      const SolidObservables obs = solver.observables(center);
      sink += obs.elastic_energy + obs.kinetic_energy + obs.mean_radial_displacement;
      lap(kObservables);
    }
    if (rep > 0) reps.push_back(cpu);
  }
  std::printf("coupled solid step (%zu nodes, %zu interface nodes, %d substeps, %d threads, %d "
              "steps x %d repetitions, caches flushed between steps), ms CPU per step, median "
              "(min) of the repetitions:\n",
              solver.network().node_count(), m, solver.substeps(), omp_get_max_threads(), o.steps,
              o.repetitions);
  double total_median = 0.0;
  for (int p = 0; p <= kParts; ++p) {
    std::vector<double> v;
    for (const auto& r : reps) {
      double t = 0.0;
      for (int q = 0; q < kParts; ++q) t += (p == kParts || p == q) ? r[q] : 0.0;
      v.push_back(1e3 * t / o.steps);
    }
    std::sort(v.begin(), v.end());
    if (p == kParts) total_median = v[v.size() / 2];
    std::printf("  %-14s %7.3f (%7.3f)\n", p == kParts ? "total" : names[p], v[v.size() / 2],
                v.front());
  }
  // The bits of the final state, the last reply and the observables (FNV-1a), to compare builds.
  std::uint64_t hash = 14695981039346656037ull;
  const auto add = [&](const double* p, std::size_t count) {
    const auto* bytes = reinterpret_cast<const unsigned char*>(p);
    for (std::size_t b = 0; b < count * sizeof(double); ++b) hash = (hash ^ bytes[b]) * 1099511628211ull;
  };
  for (const NodeArrays* a : {&solver.positions(), &solver.velocities(), &solver.spring_forces(),
                              &solver.accelerations()})
    add(a->x.data(), a->size()), add(a->y.data(), a->size()), add(a->z.data(), a->size());
  add(frames_file.data + (step % 2) * 6 * m, 6 * m);
  const SolidObservables obs = solver.observables(center);
  const double values[] = {obs.elastic_energy, obs.kinetic_energy, obs.mean_radial_displacement,
                           obs.center_of_mass.x(), obs.mean_velocity.y(), sink};
  add(values, 6);
  std::printf("coupled solid step: %.3f ms CPU per step (median); elastic energy %.17g; state "
              "hash %016llx\n",
              total_median, obs.elastic_energy, static_cast<unsigned long long>(hash));
  return 0;
}

int run(const Options& o) {
  using namespace lbmlsm::solid;
  if (o.threads > 0) omp_set_num_threads(o.threads);
  const int threads = omp_get_max_threads();
  const double E = o.young, rho = 11.25;
  const Eigen::Vector3d center(0.0, 0.0, 0.0);

  Clock::time_point t0 = Clock::now();
  SpringNetwork network(spherical_shell_sites(o.radius, o.thickness), center, E, rho);
  if (o.membrane == 1) network.set_stiffness_scales(membrane_stiffness_scales(network, center));
  const double build_s = seconds_since(t0);
  t0 = Clock::now();
  const StabilityReport stability = o.stability_check == 1
                                        ? check_stability(network, o.substeps, 1.0)
                                        : bound_stability(network, o.substeps);
  const double stability_s = seconds_since(t0);
  const std::size_t nodes = network.node_count();
  const std::size_t bonds = network.bond_count();
  std::printf(
      "setup: network %.3f s, %s %.3f s (omega_max = %.4f, bound %.4f, "
      "limit dt = %.4f, LSM dt = %.4f)\n",
      build_s,
      o.stability_check == 1 ? "stability check (Lanczos)" : "stability bound (no Lanczos)",
      stability_s, stability.omega_max, stability.omega_max_bound,
      stability.stability_limit_dt, stability.lsm_time_step);

  LatticeSpringSolver solver(std::move(network), stability.substeps, 1.0);
  solver.apply_radial_strain(center, 0.01);  // the paper's breathing-mode start
  if (o.coupled == 1) return coupled_step(solver, o, center);

  std::vector<double> times;
  double min_cpu = 1e300;
  for (int rep = 0; rep <= o.repetitions; ++rep) {  // rep 0: warm-up
    t0 = Clock::now();
    const double c0 = cpu_seconds();
    for (int s = 0; s < o.steps; ++s) solver.advance();
    const double t = seconds_since(t0);
    if (rep > 0) times.push_back(t), min_cpu = std::min(min_cpu, cpu_seconds() - c0);
  }
  std::sort(times.begin(), times.end());
  const double median = times[times.size() / 2];
  const KernelTimes kernels = time_kernels(solver, o.repetitions);
  const Limits limits = measure_limits(nodes, bonds, o.repetitions);
  const Overhead overhead = measure_overhead(solver, o, center);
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
  const double substep_ms = 1e3 * median / lsm_steps;
  const double substep_cpu_ms = 1e3 * min_cpu / lsm_steps;
  std::printf(
      "LSM step: %.3f ms wall (median), %.3f ms wall (min), %.3f ms CPU summed over threads "
      "(min) = %.3g spring updates per CPU second\n",
      substep_ms, 1e3 * times.front() / lsm_steps, substep_cpu_ms,
      static_cast<double>(bonds) / (1e-3 * substep_cpu_ms));
  std::printf(
      "forces only (min of %d): plane-sweep kernel %.3f ms wall, %.3f ms CPU; reference gather "
      "kernel %.3f ms wall, %.3f ms CPU\n",
      o.repetitions, 1e3 * kernels.sweep.wall, 1e3 * kernels.sweep.cpu,
      1e3 * kernels.reference.wall, 1e3 * kernels.reference.cpu);
  std::printf(
      "limits per LSM step (min of %d): state stream %.3f ms wall, %.3f ms CPU (%.1f GB/s wall, "
      "15 doubles per node); bond arithmetic %.3f ms wall, %.3f ms CPU (%.3g bonds per CPU "
      "second, L1 data)\n",
      o.repetitions, 1e3 * limits.stream.wall, 1e3 * limits.stream.cpu,
      120.0 * static_cast<double>(nodes) / limits.stream.wall * 1e-9, 1e3 * limits.arithmetic.wall,
      1e3 * limits.arithmetic.cpu, static_cast<double>(bonds) / limits.arithmetic.cpu);
  const Cost outside{overhead.load_forces.wall + overhead.gather.wall +
                         overhead.observables.wall + overhead.check.wall,
                     overhead.load_forces.cpu + overhead.gather.cpu + overhead.observables.cpu +
                         overhead.check.cpu};
  std::printf(
      "per coupling step outside the LSM steps (min of %d, %zu interface nodes): load forces "
      "%.3f ms wall, %.3f ms CPU; interface gather %.3f, %.3f; observables %.3f, %.3f; full "
      "guard check / %d %.3f, %.3f; total %.3f ms wall, %.3f ms CPU\n",
      o.repetitions, overhead.interface_nodes, 1e3 * overhead.load_forces.wall,
      1e3 * overhead.load_forces.cpu, 1e3 * overhead.gather.wall, 1e3 * overhead.gather.cpu,
      1e3 * overhead.observables.wall, 1e3 * overhead.observables.cpu,
      SolidGuards::kDefaultCheckEvery, 1e3 * overhead.check.wall, 1e3 * overhead.check.cpu,
      1e3 * outside.wall, 1e3 * outside.cpu);
  std::printf(
      "fused into the last LSM sweep (min of %d): advance() %.3f ms wall, %.3f ms CPU; with the "
      "elastic energy and the interface r, v %.3f, %.3f (+%.3f ms CPU, against %.3f ms CPU of the "
      "separate passes); observables with the kept energy %.3f, %.3f\n",
      o.repetitions, 1e3 * overhead.advance_plain.wall, 1e3 * overhead.advance_plain.cpu,
      1e3 * overhead.advance_outputs.wall, 1e3 * overhead.advance_outputs.cpu,
      1e3 * (overhead.advance_outputs.cpu - overhead.advance_plain.cpu),
      1e3 * (overhead.gather.cpu + overhead.observables.cpu - overhead.observables_kept.cpu),
      1e3 * overhead.observables_kept.wall, 1e3 * overhead.observables_kept.cpu);
  const double floor_cpu = std::max(limits.stream.cpu, limits.arithmetic.cpu);
  std::printf("solid LSM step: %.3f ms CPU; floor %.3f ms CPU; ratio %.2f\n", substep_cpu_ms,
              1e3 * floor_cpu, substep_cpu_ms / (1e3 * floor_cpu));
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
