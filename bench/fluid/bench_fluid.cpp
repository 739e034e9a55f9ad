// bench_fluid: lattice updates per second of lbmlsm::fluid's kernels, and the fraction of the
// memory-bandwidth roofline the fast kernel reaches.
//
// Roofline: a D3Q19 update in float64 must read and write 19 doubles, 19 × 8 × 2 = 304 bytes,
// so bandwidth / 304 B is the most lattice updates per second any scheme can reach. The
// bandwidth is measured in the same run by an in-place read-modify-write stream
// a[i] = s·a[i] + t over a 1 GiB array (2 × 8 bytes per element, no write-allocate), like the
// in-place AA pattern of the kernel. Figures are medians over repetitions; the machine is shared,
// so rerun when it is quiet.
#include <omp.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/fluid/fast_fluid_lattice.hpp"
#include "lbmlsm/fluid/reference_fluid_lattice.hpp"

namespace {

using lbmlsm::fluid::FastFluidLattice;
using lbmlsm::fluid::FluidLattice;
using lbmlsm::fluid::FluidMoments;
using lbmlsm::fluid::Grid;
using lbmlsm::fluid::Index;
using lbmlsm::fluid::ReferenceFluidLattice;
using lbmlsm::fluid::RelaxationParameters;
using Clock = std::chrono::steady_clock;

constexpr double kBytesPerUpdate = 19 * 8 * 2;

struct Options {
  std::vector<int> sizes{128, 256};
  int repetitions = 7;
  int reference_size = 32;
  double stream_gib = 1.0;
  std::int64_t stream19_nodes = 0;  // > 0: only the 19-array stream over this many nodes
  bool sphere = false;              // the paper's spherical fluid region instead of the boxes
  int sphere_radius = 45;
  int sphere_box = 110;
  double sphere_evict_mb = 0.0;  // > 0: a pass over this many MB before each timed step
  bool sphere_moments = false;   // also: step() + fluid_moments() against step_with_moments()
};

void print_help() {
  std::printf(
      "Usage: bench_fluid [--sizes N,N,...] [--repetitions R] [--reference-size N]\n"
      "                   [--stream-gib G] [--stream19 NODES]\n"
      "                   [--sphere [--sphere-radius R] [--sphere-box N] [--sphere-evict MB]\n"
      "                    [--sphere-moments]]\n"
      "                   [--help]\n\n"
      "Measures the fast D3Q19 kernel (lbmlsm::fluid::FastFluidLattice) on a fully fluid\n"
      "periodic N^3 box (default N = 128 and 256), lambda = lambda_B = -1, after a warm-up, as\n"
      "the median of R timed repetitions (default 7). Each repetition is preceded by one pass of\n"
      "an in-place stream a[i] = s*a[i] + t over a G GiB array (default 1; 16 bytes per element)\n"
      "that measures the memory bandwidth in the same conditions (median of the R passes).\n"
      "Prints\n"
      "  fluid N^3: <MLUPS> MLUPS, bandwidth <GB/s> GB/s, roofline fraction <MLUPS/(BW/304 B)>\n"
      "Then the reference kernel at --reference-size (default 32) for comparison.\n"
      "--stream19 NODES: only the in-place stream over 19 padded arrays of NODES doubles each\n"
      "(the 19 populations of NODES lattice nodes; 304 bytes per node and pass), median of R\n"
      "passes after one warm-up pass. Prints\n"
      "  stream19: <NODES> nodes x 19 arrays: bandwidth <GB/s> GB/s (min <>, max <>, <R> passes)\n"
      "(scripts/lbmlsm bench coupled uses it for the fluid nodes' roofline).\n"
      "--sphere: the paper's fluid geometry instead of the boxes: in an N^3 box (default 110)\n"
      "the nodes X from the centre with |X| < R (default 45; 381 405 fluid nodes) are FLUID,\n"
      "all others SOLID (145 794 bounce-back links), walls rotating (v_b = 2e-4 e_z x X),\n"
      "lambda = lambda_B = -1. Alternates R timed runs of an even number of steps with passes\n"
      "of the 19-array in-place stream over as many nodes as there are fluid nodes, and prints\n"
      "  sphere R=<R> in <N>^3: <nodes> fluid nodes, <links> links: <ms> ms per step, <MLUPS>\n"
      "  MLUPS (fluid nodes); 19-array bandwidth <GB/s> GB/s; roofline <ms> ms; fraction <x>\n"
      "(--sphere-evict MB: a pass over an MB-sized buffer before each timed step, as the coupled\n"
      "step's mapping does between two lattice steps, so that every step starts cold)\n"
      "(fraction = roofline time / step time, the roofline being 304 B per fluid node over the\n"
      "19-array bandwidth; medians of the R repetitions), the same ratio in CPU time (summed over\n"
      "threads) of a step and of a 19-array sweep, a fingerprint of the state after the timed\n"
      "steps (FNV-1a of the fluid nodes' distributions and the link forces: equal fingerprints\n"
      "mean bit-identical kernels), then the CPU time of an incremental\n"
      "update_geometry() after 256 surface nodes were destroyed or re-created (median of 2R).\n"
      "--sphere-moments: then R pairs of runs (order ABBA) of the step followed by the separate\n"
      "moments pass (step(); fluid_moments(): what the fluid process did before the fused pass)\n"
      "and of step_with_moments() (the fused pass), same steps, same --sphere-evict; prints\n"
      "  sphere moments: separate <ms> ms CPU (<ms> wall), fused <ms> ms CPU (<ms> wall) per step;\n"
      "  fused/separate CPU per pair: ...\n"
      "Threads: OpenMP (OMP_NUM_THREADS; set OMP_PROC_BIND=close OMP_PLACES=cores to pin).\n");
}

std::vector<int> parse_sizes(const std::string& text) {
  std::vector<int> sizes;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const int n = std::atoi(item.c_str());
    LBMLSM_CHECK(n >= 4, "--sizes: '" << item << "' is not a lattice size >= 4");
    sizes.push_back(n);
  }
  LBMLSM_CHECK(!sizes.empty(), "--sizes: no size given");
  return sizes;
}

Options parse(int argc, char** argv) {
  Options o;
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    const auto value = [&]() -> std::string {
      LBMLSM_CHECK(a + 1 < argc, arg << " needs a value (see --help)");
      return argv[++a];
    };
    if (arg == "--help" || arg == "-h") {
      print_help();
      std::exit(0);
    } else if (arg == "--sizes") {
      o.sizes = parse_sizes(value());
    } else if (arg == "--repetitions") {
      o.repetitions = std::atoi(value().c_str());
      LBMLSM_CHECK(o.repetitions >= 1, "--repetitions must be >= 1");
    } else if (arg == "--reference-size") {
      o.reference_size = std::atoi(value().c_str());
      LBMLSM_CHECK(o.reference_size >= 0, "--reference-size must be >= 0 (0 = skip)");
    } else if (arg == "--stream19") {
      o.stream19_nodes = std::atoll(value().c_str());
      LBMLSM_CHECK(o.stream19_nodes >= 1, "--stream19 needs a positive node count");
    } else if (arg == "--sphere") {
      o.sphere = true;
    } else if (arg == "--sphere-radius") {
      o.sphere_radius = std::atoi(value().c_str());
      LBMLSM_CHECK(o.sphere_radius >= 2, "--sphere-radius must be an integer >= 2");
    } else if (arg == "--sphere-box") {
      o.sphere_box = std::atoi(value().c_str());
      LBMLSM_CHECK(o.sphere_box >= 4, "--sphere-box must be an integer >= 4");
    } else if (arg == "--sphere-evict") {
      o.sphere_evict_mb = std::atof(value().c_str());
      LBMLSM_CHECK(o.sphere_evict_mb >= 0.0, "--sphere-evict must be >= 0 (MB)");
    } else if (arg == "--sphere-moments") {
      o.sphere_moments = true;
    } else if (arg == "--stream-gib") {
      o.stream_gib = std::atof(value().c_str());
      LBMLSM_CHECK(o.stream_gib > 0.0, "--stream-gib must be positive");
    } else {
      LBMLSM_CHECK(false, "unknown argument '" << arg << "' (see --help)");
    }
  }
  return o;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// CPU seconds of the calling thread.
double thread_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

/// CPU seconds of this process (all threads).
double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

/// The in-place read-modify-write stream a[i] = s·a[i] + t over a GiB-sized array, first
/// touched by the threads that stream it.
class Stream {
 public:
  explicit Stream(double gib)
      : n_(static_cast<std::int64_t>(gib * (1 << 30) / sizeof(double))),
        a_(new double[static_cast<std::size_t>(n_)]) {  // not touched yet
    double* p = a_.get();
    const std::int64_t n = n_;
#pragma omp parallel for schedule(static)
    for (std::int64_t i = 0; i < n; ++i) p[i] = 1.0;
  }
  /// One timed pass; returns GB/s (1e9 bytes/s), counting 2 × 8 bytes per element.
  double pass() {
    double* p = a_.get();
    const std::int64_t n = n_;
    const double s = 0.999999, t = 1e-6;
    const auto start = Clock::now();
#pragma omp parallel for schedule(static)
    for (std::int64_t i = 0; i < n; ++i) p[i] = s * p[i] + t;
    const double dt = seconds_since(start);
    return 2.0 * 8.0 * static_cast<double>(n) / dt / 1e9;
  }

 private:
  std::int64_t n_;
  std::unique_ptr<double[]> a_;
};

/// The same in-place stream over 19 arrays of `nodes` values, as the 19 populations of a D3Q19
/// lattice in structure-of-arrays layout: a[k][i] = s·a[k][i] + t for every k at each i.
/// The arrays are padded apart (a stride of a multiple of 4 KiB plus 192 bytes × k), because
/// equal power-of-two strides put all 19 streams into the same cache sets and read several
/// times slower.
class Stream19 {
 public:
  explicit Stream19(std::int64_t nodes)
      : n_(nodes), stride_((nodes + 511) / 512 * 512 + 24), a_(new double[static_cast<std::size_t>(19 * stride_)]) {
    double* p = a_.get();
    const std::int64_t n = n_, stride = stride_;
#pragma omp parallel for schedule(static)
    for (std::int64_t i = 0; i < n; ++i)
      for (int k = 0; k < 19; ++k) p[k * stride + i] = 1.0;
  }
  /// One timed pass of enough sweeps to move ≥ 0.5 GB (a single sweep of a small lattice is
  /// too short to time on a shared machine); returns GB/s, counting 19 × 2 × 8 = 304 bytes per
  /// node and sweep. If cpu_ms_per_sweep is given, it receives the CPU time of one sweep summed
  /// over the threads (on a shared machine a steadier comparison than the wall time).
  double pass(double* cpu_ms_per_sweep = nullptr) {
    double* p = a_.get();
    const std::int64_t n = n_, stride = stride_;
    constexpr std::int64_t kBlock = 1024;  // nodes per block: all 19 streams advance together
    const double s = 0.999999, t = 1e-6;
    const int sweeps = std::max(1, static_cast<int>(5e8 / (kBytesPerUpdate * static_cast<double>(n))));
    const double cpu0 = process_cpu_seconds();
    const auto start = Clock::now();
    for (int sweep = 0; sweep < sweeps; ++sweep) {
#pragma omp parallel for schedule(static)
      for (std::int64_t b = 0; b < n; b += kBlock) {
        const std::int64_t end = std::min(n, b + kBlock);
        for (int k = 0; k < 19; ++k) {
          double* a = p + k * stride;
          for (std::int64_t i = b; i < end; ++i) a[i] = s * a[i] + t;
        }
      }
    }
    const double dt = seconds_since(start);
    if (cpu_ms_per_sweep != nullptr) *cpu_ms_per_sweep = 1e3 * (process_cpu_seconds() - cpu0) / sweeps;
    return kBytesPerUpdate * static_cast<double>(n) * sweeps / dt / 1e9;
  }

 private:
  std::int64_t n_, stride_;
  std::unique_ptr<double[]> a_;
};

/// MLUPS of `steps` steps of `lattice`.
double timed_steps(FluidLattice& lattice, int steps) {
  const auto start = Clock::now();
  for (int s = 0; s < steps; ++s) lattice.step();
  return static_cast<double>(lattice.fluid_node_count()) * steps / seconds_since(start) / 1e6;
}

/// The paper's fluid region (R = 45 inside the shell of Sec. III, in the 110³ box): FLUID
/// inside |X| < R of the box centre, SOLID elsewhere, rotating walls. Prints the step
/// time against the 19-array roofline of its fluid nodes, measured alternately in the same run.
void bench_sphere(const Options& options) {
  const int n = options.sphere_box, radius = options.sphere_radius;
  LBMLSM_CHECK(2 * radius + 2 < n, "--sphere-radius " << radius << " does not fit into the "
                                                       << n << "^3 box with a wall around it");
  const Grid grid(n, n, n);
  FastFluidLattice lattice(grid, 1.0, RelaxationParameters{-1.0, -1.0});
  const int c = n / 2;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const int dx = x - c, dy = y - c, dz = z - c;
        if (dx * dx + dy * dy + dz * dz >= radius * radius)
          lattice.set_node_type(grid.index(x, y, z), lbmlsm::fluid::NodeType::SOLID);
      }
  lattice.update_geometry(FluidLattice::GeometryUpdate::Full);
  const Eigen::Vector3d centre(c, c, c);
  // A rigid rotation (tangential walls: no net mass in or out, the fluid stays near rho_0).
  const Eigen::Vector3d omega(0.0, 0.0, 2e-4);
  lattice.set_wall_velocities([&](const Eigen::Vector3d& r) { return omega.cross(r - centre); });
  const std::int64_t fluid = lattice.fluid_node_count();
  Stream19 stream(fluid);
  stream.pass();  // warm-up
  lattice.step();
  lattice.step();
  // Steps per repetition: ~0.1 s of work at ~100 MLUPS, and even (one AA pair).
  const int steps = std::max(2, static_cast<int>(1e7 / static_cast<double>(fluid)) / 2 * 2);
  // --sphere-evict: the coupled step runs the Eq. 13 mapping (over 100 MB of lists and weights)
  // between two lattice steps, so each step starts with none of its data in the caches. A
  // read-modify-write pass over a buffer of that size before each step (not timed) does the same.
  std::vector<double> evict(static_cast<std::size_t>(options.sphere_evict_mb * 1e6 / sizeof(double)), 1.0);
  const auto evict_caches = [&evict]() {
    double* e = evict.data();
    const auto n = static_cast<std::int64_t>(evict.size());
#pragma omp parallel for schedule(static)
    for (std::int64_t i = 0; i < n; ++i) e[i] = 0.5 * e[i] + 0.5;
  };
  std::vector<double> bandwidths, step_ms, cpu_ms, stream_cpu_ms;
  for (int r = 0; r < options.repetitions; ++r) {
    double sweep_cpu_ms = 0.0;
    bandwidths.push_back(stream.pass(&sweep_cpu_ms));
    stream_cpu_ms.push_back(sweep_cpu_ms);
    if (evict.empty()) {
      const double cpu0 = process_cpu_seconds();
      const auto start = Clock::now();
      for (int s = 0; s < steps; ++s) lattice.step();
      step_ms.push_back(1e3 * seconds_since(start) / steps);
      cpu_ms.push_back(1e3 * (process_cpu_seconds() - cpu0) / steps);
    } else {
      double wall = 0.0, cpu = 0.0;
      for (int s = 0; s < steps; ++s) {
        evict_caches();
        const double cpu0 = process_cpu_seconds();
        const auto start = Clock::now();
        lattice.step();
        wall += seconds_since(start);
        cpu += process_cpu_seconds() - cpu0;
      }
      step_ms.push_back(1e3 * wall / steps);
      cpu_ms.push_back(1e3 * cpu / steps);
    }
  }
  // Fingerprint of the state after the timed steps (a deterministic number of them): FNV-1a over
  // the bytes of every fluid node's 19 distributions and every link's force. Two builds of the
  // kernel compute the same thing bit for bit if, and only if (up to hash collisions), they
  // print the same fingerprint.
  std::uint64_t fingerprint = 1469598103934665603ull;
  const auto hash = [&fingerprint](const double* v, int count) {
    const auto* bytes = reinterpret_cast<const unsigned char*>(v);
    for (std::size_t k = 0; k < sizeof(double) * static_cast<std::size_t>(count); ++k)
      fingerprint = (fingerprint ^ bytes[k]) * 1099511628211ull;
  };
  for (Index node = 0; node < grid.size(); ++node) {
    if (lattice.node_type(node) != lbmlsm::fluid::NodeType::FLUID) continue;
    double f[19];
    lattice.get_distributions(node, f);
    hash(f, 19);
  }
  for (const auto& link : lattice.boundary_links()) hash(link.force.data(), 3);
  const std::int64_t steps_done = 2 + static_cast<std::int64_t>(steps) * options.repetitions;
  // Node creation and destruction of a breathing shell: 2 × 256 surface nodes change type, then
  // the incremental update_geometry() (serial); CPU time of the update alone, median.
  std::vector<Index> surface;
  for (const auto& link : lattice.boundary_links())
    if (surface.empty() || surface.back() != link.node) surface.push_back(link.node);
  std::vector<double> update_ms;
  for (int r = 0; r < 2 * options.repetitions; ++r) {
    for (std::size_t k = 0; k < 256; ++k) {
      const Index node = surface[(k * 997 + static_cast<std::size_t>(r / 2) * 131) % surface.size()];
      if (r % 2 == 0) {
        lattice.convert_to_solid(node);
      } else {
        lattice.convert_to_fluid(node, 1.0, Eigen::Vector3d::Zero());
      }
    }
    const double cpu0 = thread_cpu_seconds();
    lattice.update_geometry();
    update_ms.push_back(1e3 * (thread_cpu_seconds() - cpu0));
  }
  const double bandwidth = median(bandwidths), ms = median(step_ms);
  const double roofline_ms = 1e3 * kBytesPerUpdate * static_cast<double>(fluid) / (bandwidth * 1e9);
  std::printf(
      "sphere R=%d in %d^3: %lld fluid nodes, %zu links: %.3f ms per step, %.1f MLUPS (fluid "
      "nodes); 19-array bandwidth %.2f GB/s; roofline %.3f ms; fraction %.2f  (step ms min/max "
      "%.3f/%.3f, CPU %.3f ms per step summed over threads, GB/s min/max %.1f/%.1f; %d x %d "
      "steps, %d threads)\n",
      radius, n, static_cast<long long>(fluid), lattice.boundary_links().size(), ms,
      static_cast<double>(fluid) / (ms * 1e3), bandwidth, roofline_ms, roofline_ms / ms,
      *std::min_element(step_ms.begin(), step_ms.end()),
      *std::max_element(step_ms.begin(), step_ms.end()), median(cpu_ms),
      *std::min_element(bandwidths.begin(), bandwidths.end()),
      *std::max_element(bandwidths.begin(), bandwidths.end()), options.repetitions, steps,
      omp_get_max_threads());
  // The same comparison in CPU time (summed over threads) of one step and one sweep of the
  // 19-array stream over as many nodes: less sensitive to other jobs than the wall times.
  const double stream_cpu = median(stream_cpu_ms), step_cpu = median(cpu_ms);
  std::printf("sphere CPU: %.3f ms per step, 19-array sweep %.3f ms; CPU fraction %.2f\n", step_cpu,
              stream_cpu, stream_cpu / step_cpu);
  std::printf("sphere state fingerprint %016llx after %lld steps\n",
              static_cast<unsigned long long>(fingerprint), static_cast<long long>(steps_done));
  std::printf("sphere update_geometry (incremental, 256 nodes changed): %.3f ms CPU (median of %zu)\n",
              median(update_ms), update_ms.size());
  if (!options.sphere_moments) return;
  // The fluid process's step with its observables: the separate moments pass after the step
  // (before the fused pass) against step_with_moments(), alternated ABBA in this process.
  std::vector<double> cpu_of[2], wall_of[2];
  double sink = 0.0;
  for (int r = 0; r < 2 * options.repetitions; ++r) {
    const int fused = (r % 2) ^ ((r / 2) % 2);
    double wall = 0.0, cpu = 0.0;
    for (int s = 0; s < steps; ++s) {
      if (!evict.empty()) evict_caches();
      const double cpu0 = process_cpu_seconds();
      const auto start = Clock::now();
      FluidMoments m;
      if (fused != 0) {
        m = lattice.step_with_moments();
      } else {
        lattice.step();
        m = lattice.fluid_moments();
      }
      wall += seconds_since(start);
      cpu += process_cpu_seconds() - cpu0;
      sink += m.mass;
    }
    cpu_of[fused].push_back(1e3 * cpu / steps);
    wall_of[fused].push_back(1e3 * wall / steps);
  }
  std::printf("sphere moments: separate %.3f ms CPU (%.3f wall), fused %.3f ms CPU (%.3f wall) per "
              "step (medians of %d x %d steps each; mass sum %.6g)\n",
              median(cpu_of[0]), median(wall_of[0]), median(cpu_of[1]), median(wall_of[1]),
              options.repetitions, steps, sink);
  std::printf("sphere moments: fused/separate CPU per pair:");
  for (int r = 0; r < options.repetitions; ++r)
    std::printf(" %.3f", cpu_of[1][static_cast<std::size_t>(r)] / cpu_of[0][static_cast<std::size_t>(r)]);
  std::printf("; wall:");
  for (int r = 0; r < options.repetitions; ++r)
    std::printf(" %.3f", wall_of[1][static_cast<std::size_t>(r)] / wall_of[0][static_cast<std::size_t>(r)]);
  std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Options options = parse(argc, argv);
    if (options.stream19_nodes > 0) {
      Stream19 stream(options.stream19_nodes);
      stream.pass();  // warm-up
      std::vector<double> bandwidths;
      for (int r = 0; r < options.repetitions; ++r) bandwidths.push_back(stream.pass());
      std::printf("stream19: %lld nodes x 19 arrays: bandwidth %.2f GB/s (min %.2f, max %.2f, %d passes, %d threads)\n",
                  static_cast<long long>(options.stream19_nodes), median(bandwidths),
                  *std::min_element(bandwidths.begin(), bandwidths.end()),
                  *std::max_element(bandwidths.begin(), bandwidths.end()), options.repetitions,
                  omp_get_max_threads());
      return 0;
    }
    if (options.sphere) {
      bench_sphere(options);
      return 0;
    }
    const char* bind = std::getenv("OMP_PROC_BIND");
    std::printf("bench_fluid: %d OpenMP threads, OMP_PROC_BIND=%s, float64, D3Q19 AA pattern\n",
                omp_get_max_threads(), bind != nullptr ? bind : "(unset)");
    const RelaxationParameters relaxation{-1.0, -1.0};
    Stream stream(options.stream_gib);
    for (const int n : options.sizes) {
      FastFluidLattice lattice(Grid(n, n, n), 1.0, relaxation);
      // Steps per repetition: ~0.2 s of work at ~100 MLUPS, and even (one AA pair).
      const double nodes = static_cast<double>(n) * n * n;
      const int steps = std::max(2, static_cast<int>(2e7 / nodes) / 2 * 2);
      // Warm-up, then repetitions that alternate a stream pass and a kernel timing, so that
      // both medians see the same (shared, noisy) machine.
      stream.pass();
      timed_steps(lattice, 2);
      std::vector<double> bandwidths, rates;
      for (int r = 0; r < options.repetitions; ++r) {
        bandwidths.push_back(stream.pass());
        rates.push_back(timed_steps(lattice, steps));
      }
      const double bandwidth = median(bandwidths), rate = median(rates);
      const double roofline = bandwidth * 1e9 / kBytesPerUpdate / 1e6;
      std::printf(
          "fluid %d^3: %.1f MLUPS, bandwidth %.1f GB/s, roofline fraction %.2f"
          "  (roofline %.1f MLUPS; MLUPS min/max %.1f/%.1f, GB/s min/max %.1f/%.1f; "
          "%d x %d steps)\n",
          n, rate, bandwidth, rate / roofline, roofline,
          *std::min_element(rates.begin(), rates.end()),
          *std::max_element(rates.begin(), rates.end()),
          *std::min_element(bandwidths.begin(), bandwidths.end()),
          *std::max_element(bandwidths.begin(), bandwidths.end()), options.repetitions, steps);
      std::fflush(stdout);
    }
    if (options.reference_size > 0) {
      const int n = options.reference_size;
      ReferenceFluidLattice reference(Grid(n, n, n), 1.0, relaxation);
      timed_steps(reference, 1);
      std::vector<double> rates;
      for (int r = 0; r < 3; ++r) rates.push_back(timed_steps(reference, 2));
      const double rate = median(rates);
      FastFluidLattice fast(Grid(n, n, n), 1.0, relaxation);
      timed_steps(fast, 2);
      rates.clear();
      for (int r = 0; r < options.repetitions; ++r) rates.push_back(timed_steps(fast, 20));
      const double fast_rate = median(rates);
      std::printf("reference %d^3: %.2f MLUPS (serial, two arrays); fast %d^3: %.1f MLUPS (%s)\n",
                  n, rate, n, fast_rate,
                  fast.fluid_node_count() > FastFluidLattice::parallel_threshold
                      ? "OpenMP"
                      : "serial: at or below the fast kernel's OpenMP threshold");
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_fluid: %s\n", e.what());
    return 1;
  }
  return 0;
}
