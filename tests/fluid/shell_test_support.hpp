#pragma once
/// @file shell_test_support.hpp
/// The shell set-up shared by the ShellCoupling tests (paper Sec. II C, Sec. III A): a spherical
/// shell of LSM nodes at integer offsets, its rigid or breathing motion, brute-force versions of
/// Eq. (13) and of the √3/2 classification, and a coupling run of a moving shell with fluid.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "lbmlsm/fluid/fluid_lattice.hpp"
#include "lbmlsm/fluid/relaxation.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"

namespace lbmlsm::fluid::test {

/// λ = λ_B = −1 (η = η_B = 1/6): the relaxation of most shell tests.
inline const RelaxationParameters kRelax{-1.0, -1.0};

/// Integer offsets X with r_in ≤ |X| < r_out: a spherical shell of LSM nodes (paper Sec. III A).
std::vector<Eigen::Vector3d> shell_offsets(double r_in, double r_out);

/// A rigid or breathing motion of the shell: x = c + d + X (1 + ε), v = ḋ + X ε̇ + ω × X.
struct Motion {
  Eigen::Vector3d centre;
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();
  double strain = 0.0;
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  double strain_rate = 0.0;
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();
};

/// Fills x, v (packed x0 y0 z0 x1 …) with the positions and velocities of `offsets` under `m`.
void apply(const Motion& m, const std::vector<Eigen::Vector3d>& offsets, std::vector<double>& x,
           std::vector<double>& v);

/// The LSM node j of a packed array.
Eigen::Vector3d at(const std::vector<double>& packed, std::size_t j);

/// Eq. (13) by brute force over all LSM nodes, ascending order; also the weighted centroid.
Eigen::Vector3d brute_eq13(const Eigen::Vector3d& p, const std::vector<double>& x,
                           const std::vector<double>& v, double D, Eigen::Vector3d* centroid,
                           bool* found);

/// Squared distance from p to the nearest LSM node of x.
double min_distance2(const Eigen::Vector3d& p, const std::vector<double>& x);

/// Brute-force check of the classification invariant: SOLID ⇔ within √3/2 of an LSM node; no
/// FLUID node next to an INACTIVE one.
void expect_classification(const FluidLattice& lattice, const std::vector<double>& x);

/// What a run of run_shell() recorded at every step.
struct ShellRun {
  std::vector<std::vector<Eigen::Vector3d>> wall_velocities;
  std::vector<std::vector<double>> forces;
  std::vector<CouplingStepReport> reports;
};

/// A breathing, drifting, rotating shell with fluid inside, `steps` coupling steps, on `threads`
/// OpenMP threads. check_sums: assert Σ node forces = Σ link forces every step and, on 1 thread,
/// Eq. (16) against brute force at the second step.
ShellRun run_shell(int threads, bool rebuild_every_step, int steps, double skin = 1.0,
                   bool check_sums = false, MappingPath path = MappingPath::Fast);

/// Asserts that two runs of run_shell() gave the same forces and wall velocities at every step,
/// bit for bit; `what` names the two runs in the failure messages.
void expect_bit_identical(const ShellRun& a, const ShellRun& b, const std::string& what);

}  // namespace lbmlsm::fluid::test
