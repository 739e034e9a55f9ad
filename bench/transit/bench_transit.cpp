/// bench_transit: the per-step transit of the interface arrays through the coupler's star
/// (docs/protocol.md, "Raw array frames" and "Shared-memory arrays"), without any physics.
///
/// Three processes (fork): a coupler with two ROUTER channels, a solid and a fluid with a DEALER
/// each, over ipc in a fresh private directory. Per step, as in the coupled loop: SolidStep with
/// the forces → SolidState with 2 × 3n positions/velocities (gathered into the channel's frames,
/// as solid_solver does) → the coupler's NaN check → FluidStep with the same arrays → the fluid
/// reads them (a sum) and answers FluidForces with 3n forces → the coupler's NaN check → the next
/// SolidStep. Reports per step the wall time and the CPU time of all three processes together
/// (user + system, ZeroMQ's I/O threads included: the figure that does not depend on the load),
/// alternating raw frames and shared arrays for `--pairs` pairs.
#include <malloc.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "lbmlsm/common/channel.hpp"
#include "lbmlsm/common/command_line.hpp"
#include "lbmlsm/common/stopwatch.hpp"

namespace {

using namespace lbmlsm;
using std::chrono::milliseconds;

double cpu_seconds(int who) {
  rusage u{};
  getrusage(who, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void configure(Channel& c, bool shared) {
  c.set_raw_arrays(true);
  c.set_shared_arrays(shared);
}

int solid(const std::string& endpoint, bool shared, std::size_t n, int steps) {
  Channel c(Channel::Side::kParticipant, endpoint, "coupler");
  configure(c, shared);
  c.send(proto::Envelope());  // hello: lets the coupler learn our identity
  std::vector<double> x(3 * n), v(3 * n);
  for (std::size_t i = 0; i < 3 * n; ++i) x[i] = 50.0 + 1e-3 * static_cast<double>(i % 997), v[i] = 1e-4;
  for (int s = 1; s <= steps; ++s) {
    CouplingMessage request = c.receive_message(milliseconds(0));
    for (std::size_t i = 0; i < 3 * n; ++i) v[i] += 1e-9 * request.arrays[0].data()[i];  // the forces, read
    CouplingMessage reply;
    reply.envelope.mutable_solid_state()->set_step(s);
    for (const std::vector<double>* a : {&x, &v}) {
      ArrayFrame f = c.new_array(3 * n);  // gathered into the channel's frame, as solid_solver does
      for (std::size_t i = 0; i < 3 * n; ++i) f.data()[i] = (*a)[i];
      reply.arrays.push_back(std::move(f));
    }
    c.send(std::move(reply));
  }
  (void)c.receive_message(milliseconds(0));  // the coupler's last word
  return 0;
}

int fluid(const std::string& endpoint, bool shared, std::size_t n, int steps) {
  Channel c(Channel::Side::kParticipant, endpoint, "coupler");
  configure(c, shared);
  c.send(proto::Envelope());
  double sum = 0;
  for (int s = 1; s <= steps; ++s) {
    CouplingMessage request = c.receive_message(milliseconds(0));
    for (const ArrayFrame& a : request.arrays)
      for (double value : a) sum += value;
    CouplingMessage reply;
    reply.envelope.mutable_fluid_forces()->set_step(s);
    ArrayFrame f = c.new_array(3 * n);
    for (std::size_t i = 0; i < 3 * n; ++i) f.data()[i] = 1e-6 * static_cast<double>(i % 13);
    reply.arrays.push_back(std::move(f));
    c.send(std::move(reply));
  }
  (void)c.receive_message(milliseconds(0));
  return std::isfinite(sum) ? 0 : 1;
}

void check_finite(const ArrayFrame& a) {
  LBMLSM_CHECK(first_non_finite_index(a.data(), a.size()) < 0, "non-finite value");
}

int coupler(const std::string& directory, bool shared, std::size_t n, int steps, double* wall) {
  Channel to_solid(Channel::Side::kCoupler, "ipc://" + directory + "/solid.sock", "solid");
  Channel to_fluid(Channel::Side::kCoupler, "ipc://" + directory + "/fluid.sock", "fluid");
  configure(to_solid, shared);
  configure(to_fluid, shared);
  (void)to_solid.receive_message(milliseconds(30000));
  (void)to_fluid.receive_message(milliseconds(30000));
  ArrayFrame forces(3 * n);
  for (std::size_t i = 0; i < 3 * n; ++i) forces.data()[i] = 0.0;
  Stopwatch clock;
  for (int s = 1; s <= steps; ++s) {
    CouplingMessage request;
    request.envelope.mutable_solid_step()->set_step(s);
    request.arrays.push_back(std::move(forces));
    to_solid.send(std::move(request));
    CouplingMessage state = to_solid.receive_message(milliseconds(30000));
    check_finite(state.arrays[0]);
    check_finite(state.arrays[1]);
    CouplingMessage fluid_request;
    fluid_request.envelope.mutable_fluid_step()->set_step(s);
    fluid_request.arrays.push_back(std::move(state.arrays[0]));
    fluid_request.arrays.push_back(std::move(state.arrays[1]));
    to_fluid.send(std::move(fluid_request));
    CouplingMessage reply = to_fluid.receive_message(milliseconds(30000));
    check_finite(reply.arrays[0]);
    forces = std::move(reply.arrays[0]);
  }
  *wall = clock.seconds();
  proto::Envelope bye;
  bye.mutable_shutdown();
  to_solid.send(bye);
  to_fluid.send(bye);
  return 0;
}

struct Figures {
  double wall = 0;                // seconds per step, the coupler's loop
  double cpu[3] = {0, 0, 0};      // CPU seconds per step of coupler, solid, fluid
};

/// One measurement: fork the three processes.
Figures measure(bool shared, std::size_t n, int steps, const std::string& base) {
  std::string templ = base + "/lbmlsm-transit-XXXXXX";
  LBMLSM_CHECK(::mkdtemp(templ.data()) != nullptr, "cannot make a directory in " << base);
  const std::string directory = templ;
    int pipe_fds[2];
  LBMLSM_CHECK(::pipe(pipe_fds) == 0, "pipe");
  std::vector<pid_t> children;
  for (int role = 0; role < 3; ++role) {
    const pid_t pid = ::fork();
    if (pid == 0) {
      int code = 1;
      double report[2] = {static_cast<double>(role), 0.0};  // role, then the coupler's wall time
      try {
        if (role == 0) {
          code = coupler(directory, shared, n, steps, &report[1]);
        } else if (role == 1) {
          code = solid("ipc://" + directory + "/solid.sock", shared, n, steps);
        } else {
          code = fluid("ipc://" + directory + "/fluid.sock", shared, n, steps);
        }
      } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_transit: %s\n", e.what());
      }
      // This process's CPU, all threads (ZeroMQ's I/O thread included), after the destructors
      // above (segments unlinked).
      const double message[3] = {report[0], report[1], cpu_seconds(RUSAGE_SELF)};
      (void)!::write(pipe_fds[1], message, sizeof message);
      std::_Exit(code);
    }
    children.push_back(pid);
    if (role == 0) ::usleep(100000);  // the coupler binds first
  }
  for (pid_t pid : children) {
    int status = 0;
    ::waitpid(pid, &status, 0);
    LBMLSM_CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 0, "a bench process failed");
  }
  Figures f;
  for (int k = 0; k < 3; ++k) {
    double message[3];
    LBMLSM_CHECK(::read(pipe_fds[0], message, sizeof message) == sizeof message, "no figures from a process");
    const int role = static_cast<int>(message[0]);
    if (role == 0) f.wall = message[1] / steps;
    f.cpu[role] = message[2] / steps;  // includes the set-up: small against `steps` steps
  }
  ::close(pipe_fds[0]);
  ::close(pipe_fds[1]);
  std::filesystem::remove_all(directory);
  return f;
}

}  // namespace

int main(int argc, char** argv) {
  lbmlsm::CommandLine cli("bench_transit",
                          "Transit of the interface arrays through the coupler (raw frames vs shared memory),\n"
                          "three processes over ipc, no physics: wall and CPU milliseconds per coupling step.");
  cli.add_option("nodes", "N", "interface nodes (paper scale: 207412)", "207412");
  cli.add_option("steps", "N", "coupling steps per measurement", "100");
  cli.add_option("pairs", "N", "alternating raw/shared pairs", "3");
  cli.add_option("dir", "DIR", "where the run's private directory (sockets, segments) is made", "/tmp");
  // As every lbmlsm process does (participant.cpp, coupler main.cpp): multi-MB message buffers
  // stay on the heap for reuse instead of a fresh mmap (page faults, zeroing) per message.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  try {
    if (!cli.parse(argc, argv)) return 0;
    const auto n = static_cast<std::size_t>(cli.get_double("nodes"));
    const int steps = static_cast<int>(cli.get_double("steps"));
    const int pairs = static_cast<int>(cli.get_double("pairs"));
    std::printf("bench_transit: n = %zu interface nodes (%.1f MB solid -> fluid, %.1f MB back per step), %d steps in %s; "
                "load average before %.2f\n",
                n, 48e-6 * static_cast<double>(n), 24e-6 * static_cast<double>(n), steps, cli.get("dir").c_str(), [] {
                  double l[1] = {0};
                  return ::getloadavg(l, 1) == 1 ? l[0] : -1.0;
                }());
    for (int p = 0; p < pairs; ++p) {
      for (bool shared : {false, true}) {
        const Figures f = measure(shared, n, steps, cli.get("dir"));
        std::printf("%-13s wall %8.3f ms/step   CPU ms/step: coupler %7.3f  solid %7.3f  fluid %7.3f  all %7.3f\n",
                    shared ? "shared arrays" : "raw frames", 1e3 * f.wall, 1e3 * f.cpu[0], 1e3 * f.cpu[1],
                    1e3 * f.cpu[2], 1e3 * (f.cpu[0] + f.cpu[1] + f.cpu[2]));
        std::fflush(stdout);
      }
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_transit: %s\n", e.what());
    return 1;
  }
}
