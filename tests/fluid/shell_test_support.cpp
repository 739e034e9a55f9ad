// The shell set-up shared by the ShellCoupling tests (shell_test_support.hpp).
#include "shell_test_support.hpp"

#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include <Eigen/Geometry>

#include "fluid_test_support.hpp"

namespace lbmlsm::fluid::test {

std::vector<Eigen::Vector3d> shell_offsets(double r_in, double r_out) {
  std::vector<Eigen::Vector3d> out;
  const int m = static_cast<int>(std::ceil(r_out));
  for (int z = -m; z <= m; ++z)
    for (int y = -m; y <= m; ++y)
      for (int x = -m; x <= m; ++x) {
        const double r = std::sqrt(double(x * x + y * y + z * z));
        if (r >= r_in && r < r_out) out.emplace_back(x, y, z);
      }
  return out;
}

void apply(const Motion& m, const std::vector<Eigen::Vector3d>& offsets, std::vector<double>& x,
           std::vector<double>& v) {
  x.resize(3 * offsets.size());
  v.resize(3 * offsets.size());
  for (std::size_t j = 0; j < offsets.size(); ++j) {
    const Eigen::Vector3d p = m.centre + m.shift + offsets[j] * (1.0 + m.strain);
    const Eigen::Vector3d u = m.velocity + offsets[j] * m.strain_rate + m.omega.cross(offsets[j]);
    for (int a = 0; a < 3; ++a) {
      x[3 * j + a] = p[a];
      v[3 * j + a] = u[a];
    }
  }
}

Eigen::Vector3d at(const std::vector<double>& packed, std::size_t j) {
  return Eigen::Vector3d(packed[3 * j], packed[3 * j + 1], packed[3 * j + 2]);
}

Eigen::Vector3d brute_eq13(const Eigen::Vector3d& p, const std::vector<double>& x,
                           const std::vector<double>& v, double D, Eigen::Vector3d* centroid,
                           bool* found) {
  double s = 0;
  Eigen::Vector3d sv = Eigen::Vector3d::Zero(), sx = Eigen::Vector3d::Zero();
  for (std::size_t j = 0; j < x.size() / 3; ++j) {
    const double d2 = (at(x, j) - p).squaredNorm();
    if (d2 <= D * D) {
      s += 1 / d2;
      sv += at(v, j) / d2;
      sx += at(x, j) / d2;
    }
  }
  if (centroid) *centroid = sx / s;
  if (found) *found = s > 0;
  return s > 0 ? Eigen::Vector3d(sv / s) : Eigen::Vector3d::Zero();
}

double min_distance2(const Eigen::Vector3d& p, const std::vector<double>& x) {
  double best = 1e300;
  for (std::size_t j = 0; j < x.size() / 3; ++j) best = std::min(best, (at(x, j) - p).squaredNorm());
  return best;
}

void expect_classification(const FluidLattice& lattice, const std::vector<double>& x) {
  const Grid& g = lattice.grid();
  Index wrong = 0, fluid_next_to_vacuum = 0;
  for (Index n = 0; n < g.size(); ++n) {
    const bool cov = min_distance2(g.position(n), x) <= 0.75;
    if (cov != (lattice.node_type(n) == NodeType::SOLID)) ++wrong;
    if (lattice.node_type(n) == NodeType::FLUID) {
      for (int i = 1; i < D3Q19::Q; ++i)
        if (lattice.node_type(g.neighbour(n, i)) == NodeType::INACTIVE) ++fluid_next_to_vacuum;
    }
  }
  EXPECT_EQ(wrong, 0) << "nodes whose SOLID state disagrees with the sqrt(3)/2 test";
  EXPECT_EQ(fluid_next_to_vacuum, 0);
}

ShellRun run_shell(int threads, bool rebuild_every_step, int steps, double skin,
                   bool check_sums, MappingPath path) {
  const int saved = omp_get_max_threads();
  omp_set_num_threads(threads);
  const Grid grid(40, 40, 40);
  auto lattice = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
  const double D = 5.0;
  Motion m{Eigen::Vector3d(19.6, 20.3, 19.8)};
  const auto offsets = shell_offsets(10.0, 10.0 + D + 2.0);
  std::vector<double> x, v, f(3 * offsets.size());
  apply(m, offsets, x, v);
  ShellCoupling coupling(*lattice, x, D, m.centre, skin);
  coupling.set_mapping(path);
  coupling.set_rebuild_every_step(rebuild_every_step);
  coupling.initialize(x.data());
  test::randomise(*lattice, 17);
  ShellRun run;
  for (int s = 0; s < steps; ++s) {
    const double t = s + 1.0;
    m.strain = 0.012 * std::sin(0.7 * t);
    m.strain_rate = 0.012 * 0.7 * std::cos(0.7 * t);
    m.shift = Eigen::Vector3d(0.09 * t, -0.04 * t, 0.02 * t);
    m.velocity = Eigen::Vector3d(0.09, -0.04, 0.02);
    m.omega = Eigen::Vector3d(0.0, 0.0, 0.003);
    apply(m, offsets, x, v);
    run.reports.push_back(coupling.prepare_step(x.data(), v.data()));
    lattice->step();
    coupling.spread_forces(f.data());
    std::vector<Eigen::Vector3d> vb;
    for (const BoundaryLink& l : lattice->boundary_links()) vb.push_back(l.wall_velocity);
    run.wall_velocities.push_back(vb);
    run.forces.push_back(f);
    if (check_sums && threads == 1 && s == 1) {
      // Eq. (16) by brute force over all (link, LSM node) pairs: F_j = Σ_b F_b d_jb⁻² /
      // Σ_k d_kb⁻² over the nodes within D of r_b. The code sums in its own (blocked) order, so
      // the two differ by round-off: measured 3.8e-16 of max |F_b|, bound 3e-15. An exponent
      // 2 → 2.02 in Eq. (16), even normalised consistently, changes F_j by ~1e-3 of F_b.
      const std::vector<BoundaryLink>& links = lattice->boundary_links();
      std::vector<Eigen::Vector3d> brute(offsets.size(), Eigen::Vector3d::Zero());
      double force_max = 0.0;
      for (const BoundaryLink& l : links) {
        double sum = 0.0;
        for (std::size_t j = 0; j < offsets.size(); ++j) {
          const double d2 = (at(x, j) - l.midpoint).squaredNorm();
          if (d2 <= D * D) sum += 1.0 / d2;
        }
        for (std::size_t j = 0; j < offsets.size(); ++j) {
          const double d2 = (at(x, j) - l.midpoint).squaredNorm();
          if (d2 <= D * D) brute[j] += l.force * (1.0 / d2 / sum);
        }
        force_max = std::max(force_max, l.force.cwiseAbs().maxCoeff());
      }
      double worst = 0.0;
      for (std::size_t j = 0; j < offsets.size(); ++j)
        worst = std::max(worst, (at(f, j) - brute[j]).cwiseAbs().maxCoeff());
      std::printf("[ eq16 ] max |F_j - brute force| / max |F_b| = %.2e over %zu nodes, %zu links\n",
                  worst / force_max, offsets.size(), links.size());
      EXPECT_LT(worst, 3e-15 * force_max);
    }
    if (check_sums) {
      Eigen::Vector3d nodes = Eigen::Vector3d::Zero(), scale = Eigen::Vector3d::Zero();
      for (std::size_t j = 0; j < offsets.size(); ++j) nodes += at(f, j);
      for (const BoundaryLink& l : lattice->boundary_links()) scale += l.force.cwiseAbs();
      const Eigen::Vector3d links = lattice->total_boundary_force();
      EXPECT_LT((nodes - links).norm(), 1e-12 * scale.norm()) << "step " << s;
    }
  }
  omp_set_num_threads(saved);
  return run;
}

void expect_bit_identical(const ShellRun& a, const ShellRun& b, const std::string& what) {
  ASSERT_EQ(a.forces.size(), b.forces.size()) << what;
  for (std::size_t s = 0; s < a.forces.size(); ++s) {
    ASSERT_EQ(a.forces[s].size(), b.forces[s].size()) << what << ", step " << s;
    EXPECT_EQ(std::memcmp(a.forces[s].data(), b.forces[s].data(), a.forces[s].size() * sizeof(double)), 0)
        << "forces differ between " << what << " at step " << s;
    ASSERT_EQ(a.wall_velocities[s].size(), b.wall_velocities[s].size()) << what << ", step " << s;
    for (std::size_t l = 0; l < a.wall_velocities[s].size(); ++l)
      ASSERT_EQ(a.wall_velocities[s][l], b.wall_velocities[s][l]) << what << ", step " << s;
  }
}

}  // namespace lbmlsm::fluid::test
