// ShellCoupling (paper Sec. II C, Fig. 1, Eqs. 12–16): classification, node creation and
// destruction, wall velocities (Eq. 13), force spreading (Eq. 16), Verlet-list reuse, thread
// determinism, and the mass/momentum balances of a coupling step. Also the incremental
// update_geometry() of FluidLattice that the coupling relies on.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "fluid_test_support.hpp"
#include "lbmlsm/fluid/collision.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"

namespace lbmlsm::fluid {
namespace {

using test::Kernel;
using test::make_lattice;

const RelaxationParameters kRelax{-1.0, -1.0};

/// Integer offsets X with r_in ≤ |X| < r_out: a spherical shell of LSM nodes (paper Sec. III A).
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

/// A rigid or breathing motion of the shell: x = c + d + X (1 + ε), v = ḋ + X ε̇ + ω × X.
struct Motion {
  Eigen::Vector3d centre;
  Eigen::Vector3d shift = Eigen::Vector3d::Zero();
  double strain = 0.0;
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  double strain_rate = 0.0;
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();
};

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

/// Eq. (13) by brute force over all LSM nodes, ascending order; also the weighted centroid.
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

/// Brute-force check of the classification invariant: SOLID ⇔ within √3/2 of an LSM node; no
/// FLUID node next to an INACTIVE one.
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

// ---- incremental update_geometry -------------------------------------------------------------

TEST(IncrementalGeometry, EqualsFullRebuildAndCarriesLinkOrigins) {
  // Random conversions on two fast lattices, one updated incrementally, one with full passes:
  // identical link lists, origins that name the same (node, direction), bit-identical steps.
  const Grid grid(14, 12, 10);
  FastFluidLattice inc(grid, 1.0, RelaxationParameters{-0.9, -1.1});
  FastFluidLattice full(grid, 1.0, RelaxationParameters{-0.9, -1.1});
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<Index> pick(0, grid.size() - 1);
  for (int k = 0; k < 200; ++k) {
    const Index n = pick(rng);
    inc.set_node_type(n, NodeType::SOLID);
    full.set_node_type(n, NodeType::SOLID);
  }
  inc.update_geometry();
  full.update_geometry(FluidLattice::GeometryUpdate::Full);
  test::randomise(inc, 3);
  test::randomise(full, 3);
  for (int s = 0; s < 6; ++s) {
    std::vector<BoundaryLink> before = inc.boundary_links();
    for (int k = 0; k < 30; ++k) {
      const Index n = pick(rng);
      for (FluidLattice* l : {static_cast<FluidLattice*>(&inc), static_cast<FluidLattice*>(&full)}) {
        if (l->node_type(n) == NodeType::FLUID) {
          l->convert_to_solid(n);
        } else {
          l->convert_to_fluid(n, 1.0 + 0.01 * k, Eigen::Vector3d(0.01, -0.02, 0.005 * s));
        }
      }
    }
    inc.update_geometry();
    full.update_geometry(FluidLattice::GeometryUpdate::Full);
    EXPECT_TRUE(inc.last_geometry_update_incremental());
    const auto& a = inc.boundary_links();
    const auto& b = full.boundary_links();
    ASSERT_EQ(a.size(), b.size());
    Index reused = 0;
    for (std::size_t l = 0; l < a.size(); ++l) {
      ASSERT_EQ(a[l].node, b[l].node);
      ASSERT_EQ(a[l].direction, b[l].direction);
      ASSERT_EQ(a[l].wall_node, b[l].wall_node);
      ASSERT_EQ(a[l].midpoint, b[l].midpoint);
      ASSERT_EQ(inc.link_origins()[l], full.link_origins()[l]);
      const Index o = inc.link_origins()[l];
      if (o >= 0) {
        ++reused;
        EXPECT_EQ(before[static_cast<std::size_t>(o)].node, a[l].node);
        EXPECT_EQ(before[static_cast<std::size_t>(o)].direction, a[l].direction);
      } else {
        for (const BoundaryLink& old : before)
          EXPECT_FALSE(old.node == a[l].node && old.direction == a[l].direction);
      }
    }
    EXPECT_GT(reused, 0);
    const auto wall = [](const Eigen::Vector3d& p) {
      return Eigen::Vector3d(0.01 * p.y(), -0.02, 0.003 * p.z());
    };
    inc.set_wall_velocities(wall);
    full.set_wall_velocities(wall);
    inc.step();
    full.step();
    EXPECT_EQ(test::relative_difference(inc, full), 0.0) << "step " << s;
  }
}

// ---- 1. classification --------------------------------------------------------------------------

TEST(ShellCoupling, ClassifiesStaticShellAndRefusesLeaks) {
  const Grid grid(30, 30, 30);
  auto lattice = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
  const Eigen::Vector3d c(14.7, 15.2, 14.9);
  const auto offsets = shell_offsets(10.0, 13.0);
  std::vector<double> x, v;
  apply(Motion{c}, offsets, x, v);
  ShellCoupling coupling(*lattice, x, 3.0, c);
  coupling.initialize(x.data());
  EXPECT_EQ(coupling.interface_node_count(), static_cast<Index>(offsets.size()));
  expect_classification(*lattice, x);
  // Fluid = the non-solid nodes inside the inner radius; inactive = the ones outside.
  Index fluid = 0, misplaced = 0;
  for (Index n = 0; n < grid.size(); ++n) {
    const double r = (grid.position(n) - c).norm();
    const NodeType t = lattice->node_type(n);
    if (t == NodeType::FLUID) ++fluid;
    if (t == NodeType::FLUID && r >= 10.0) ++misplaced;
    if (t == NodeType::INACTIVE && r <= 13.0 - 1.0) ++misplaced;
    if (t != NodeType::SOLID && r < 10.0 && t != NodeType::FLUID) ++misplaced;
  }
  EXPECT_EQ(misplaced, 0);
  EXPECT_EQ(fluid, lattice->fluid_node_count());
  EXPECT_GT(fluid, 3000);  // ~ (4π/3)·9.3³
  std::printf("[ classification ] fluid %lld, solid/inactive by brute force: 0 mismatches "
              "asserted\n", static_cast<long long>(fluid));
  EXPECT_TRUE(coupling.unmapped_links().empty());

  // The √3/2 radius itself (Sec. II C): the brute-force check above can only see an error in the
  // radius if some LBM–LSM distance lies near it. With the centre's fractional part (0.7, 0.2,
  // 0.88) the nearest squared distances include 0.3² + 0.8² + 0.12² = 0.7444 (inside), with
  // (0.7, 0.2, 0.85) 0.3² + 0.8² + 0.15² = 0.7525 (outside): a 1 % error in (√3/2)² either way
  // (0.7425 or 0.7575) misclassifies nodes of one of them (the mutation check's cover_radius).
  for (const double cz : {14.88, 14.85}) {
    const Eigen::Vector3d c2(14.7, 15.2, cz);
    std::vector<double> x2, v2;
    apply(Motion{c2}, offsets, x2, v2);
    auto lattice3 = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
    ShellCoupling near_radius(*lattice3, x2, 3.0, c2);
    near_radius.initialize(x2.data());
    expect_classification(*lattice3, x2);
    Index probes = 0;  // nodes within 1 % of the radius (in d²) on the side this centre tests
    for (Index n = 0; n < grid.size(); ++n) {
      const double d2 = min_distance2(grid.position(n), x2);
      if (cz == 14.88 ? (d2 > 0.7425 && d2 <= 0.75) : (d2 > 0.75 && d2 < 0.7575)) ++probes;
    }
    EXPECT_GT(probes, 0) << "no LBM-LSM distance within 1 % of the radius at centre z " << cz;
  }

  // A hole (LSM nodes removed in a cylinder of radius 1.5 along +x) lets the fluid reach the box.
  std::vector<Eigen::Vector3d> leaky;
  for (const auto& X : offsets)
    if (!(X.x() > 0 && X.y() * X.y() + X.z() * X.z() < 1.5 * 1.5)) leaky.push_back(X);
  apply(Motion{c}, leaky, x, v);
  auto lattice2 = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
  ShellCoupling leaking(*lattice2, x, 3.0, c);
  try {
    leaking.initialize(x.data());
    ADD_FAILURE() << "a leaking shell was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("reaches the box face"), std::string::npos) << e.what();
  }
  // Interior point in the solid (empty region) and outside the box.
  apply(Motion{c}, offsets, x, v);
  ShellCoupling in_solid(*lattice2, x, 3.0, c + Eigen::Vector3d(11.0, 0, 0));
  EXPECT_THROW(in_solid.initialize(x.data()), Error);
  ShellCoupling outside(*lattice2, x, 3.0, Eigen::Vector3d(-5, 0, 0));
  EXPECT_THROW(outside.initialize(x.data()), Error);
}

// ---- 2. Eq. (13) ------------------------------------------------------------------------------

TEST(ShellCoupling, WallVelocityUniformExactRotationWithinBound) {
  const Grid grid(40, 40, 40);
  auto lattice = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
  const double D = 5.0;
  Motion m{Eigen::Vector3d(19.6, 20.3, 19.8)};
  const auto offsets = shell_offsets(10.0, 10.0 + D + 2.0);
  std::vector<double> x, v;
  apply(m, offsets, x, v);
  ShellCoupling coupling(*lattice, x, D, m.centre);
  coupling.initialize(x.data());

  // Uniform U: every link gets U to round-off.
  m.velocity = Eigen::Vector3d(0.013, -0.021, 0.007);
  apply(m, offsets, x, v);
  coupling.prepare_step(x.data(), v.data());
  double worst = 0;
  for (const BoundaryLink& l : lattice->boundary_links())
    worst = std::max(worst, (l.wall_velocity - m.velocity).norm() / m.velocity.norm());
  EXPECT_LT(worst, 1e-14);  // round-off of sums of ~300 terms
  std::printf("[ uniform ] max |v_b - U| / |U| = %.2e over %zu links\n", worst,
              lattice->boundary_links().size());
  EXPECT_GT(lattice->boundary_links().size(), 4000u);

  // Rigid rotation ω × X: the inverse-square average of a linear field is the field at the
  // weighted centroid x̄_b of the nodes within D, so v_b = ω × (x̄_b − c) and the error
  // |v_b − ω × (r_b − c)| = |ω × (x̄_b − r_b)| ≤ |ω| |x̄_b − r_b| ≤ |ω| D (x̄_b lies in the ball).
  m.velocity.setZero();
  m.omega = Eigen::Vector3d(0.001, -0.002, 0.0015);
  apply(m, offsets, x, v);
  coupling.prepare_step(x.data(), v.data());
  double identity = 0, err_ratio = 0, centroid_offset = 0;
  for (const BoundaryLink& l : lattice->boundary_links()) {
    Eigen::Vector3d centroid;
    bool found = false;
    const Eigen::Vector3d brute = brute_eq13(l.midpoint, x, v, D, &centroid, &found);
    ASSERT_TRUE(found);
    identity = std::max(identity, (l.wall_velocity - m.omega.cross(centroid - m.centre)).norm());
    identity = std::max(identity, (l.wall_velocity - brute).norm());
    const double err = (l.wall_velocity - m.omega.cross(l.midpoint - m.centre)).norm();
    err_ratio = std::max(err_ratio, err / (m.omega.norm() * D));
    centroid_offset = std::max(centroid_offset, (centroid - l.midpoint).norm());
  }
  EXPECT_LT(identity, 1e-15);  // |ω|·|r| ~ 3e-2: ~1e-14 relative
  std::printf("[ rotation ] max |v_b - w x (xbar_b - c)|, |v_b - brute force| = %.2e\n", identity);
  EXPECT_LE(err_ratio, 1.0);
  EXPECT_LE(centroid_offset, D);
  std::printf("[ rotation ] max |v_b - w x (r_b - c)| / (|w| D) = %.4f; max |xbar_b - r_b| = %.4f\n",
              err_ratio, centroid_offset);
  // The centroid lies on the solid side of r_b, about one spacing away for D = 5.
  EXPECT_GT(centroid_offset, 0.5);
  EXPECT_LT(centroid_offset, 3.0);
}

// ---- 3. Eq. (16) and thread determinism ------------------------------------------------------------

struct ShellRun {
  std::vector<std::vector<Eigen::Vector3d>> wall_velocities;
  std::vector<std::vector<double>> forces;
  std::vector<CouplingStepReport> reports;
};

/// A breathing, drifting, rotating shell with fluid inside, `steps` coupling steps.
ShellRun run_shell(int threads, bool rebuild_every_step, int steps, double skin = 1.0,
                   bool check_sums = false, MappingPath path = MappingPath::Fast) {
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

TEST(ShellCoupling, SpreadForcesConserveTotalAndAreThreadIndependent) {
  const ShellRun one = run_shell(1, false, 5, 1.0, true);
  const ShellRun two = run_shell(2, false, 5, 1.0, true);
  ASSERT_EQ(one.forces.size(), two.forces.size());
  for (std::size_t s = 0; s < one.forces.size(); ++s) {
    ASSERT_EQ(one.forces[s].size(), two.forces[s].size());
    EXPECT_EQ(std::memcmp(one.forces[s].data(), two.forces[s].data(),
                          one.forces[s].size() * sizeof(double)),
              0)
        << "forces differ between 1 and 2 threads at step " << s;
    ASSERT_EQ(one.wall_velocities[s].size(), two.wall_velocities[s].size());
    for (std::size_t l = 0; l < one.wall_velocities[s].size(); ++l)
      ASSERT_EQ(one.wall_velocities[s][l], two.wall_velocities[s][l]) << "step " << s;
  }
  // The motion created and destroyed nodes (the forces are not trivially from a static wall).
  Index created = 0, destroyed = 0;
  for (const auto& r : one.reports) {
    created += r.created;
    destroyed += r.destroyed;
  }
  EXPECT_GT(created, 0);
  EXPECT_GT(destroyed, 0);
}

TEST(ShellCoupling, FastMappingEqualsReferenceToRoundOff) {
  // The two MappingPaths sum the same terms of Eqs. (13) and (16) in other groupings (lanes by
  // internal index mod 8 instead of mod 4, fused multiply-adds), so they differ by round-off
  // only; the differences feed back through the fluid over the steps. Measured over 4 steps of
  // the breathing, drifting, rotating shell: max |dv_b| / max |v_b| = 9.0e-16, max |dF_j| /
  // max |F_j| = 5.1e-16; bounds 1e-14 (sums of ~300 terms of one sign, ~300 ulp of the largest
  // term at most; a wrong weight, node set or normalisation moves them by > 1e-6).
  const int steps = 4;
  const ShellRun fast = run_shell(2, false, steps, 1.0, false, MappingPath::Fast);
  const ShellRun reference = run_shell(2, false, steps, 1.0, false, MappingPath::Reference);
  double dv = 0, vmax = 0, df = 0, fmax = 0;
  for (int s = 0; s < steps; ++s) {
    const auto u = static_cast<std::size_t>(s);
    ASSERT_EQ(fast.wall_velocities[u].size(), reference.wall_velocities[u].size());
    for (std::size_t l = 0; l < fast.wall_velocities[u].size(); ++l) {
      dv = std::max(dv, (fast.wall_velocities[u][l] - reference.wall_velocities[u][l])
                            .cwiseAbs()
                            .maxCoeff());
      vmax = std::max(vmax, reference.wall_velocities[u][l].cwiseAbs().maxCoeff());
    }
    for (std::size_t j = 0; j < fast.forces[u].size(); ++j) {
      df = std::max(df, std::abs(fast.forces[u][j] - reference.forces[u][j]));
      fmax = std::max(fmax, std::abs(reference.forces[u][j]));
    }
  }
  std::printf("[ fast vs reference ] max |dv_b| / max |v_b| = %.2e, max |dF_j| / max |F_j| = %.2e\n",
              dv / vmax, df / fmax);
  EXPECT_GT(vmax, 0.0);
  EXPECT_GT(fmax, 0.0);
  EXPECT_LT(dv, 1e-14 * vmax);
  EXPECT_LT(df, 1e-14 * fmax);
}

// ---- 4. creation and destruction ----------------------------------------------------------------

TEST(ShellCoupling, CreatedNodesGetNeighbourDensityAndWallVelocityDestroyedAreReported) {
  const Grid grid(34, 34, 34);
  auto lattice = make_lattice(Kernel::Reference, grid, 1.0, kRelax);
  const double D = 3.0;
  Motion m{Eigen::Vector3d(16.6, 17.2, 16.9)};
  const auto offsets = shell_offsets(9.0, 9.0 + D + 2.0);
  std::vector<double> x, v;
  apply(m, offsets, x, v);
  ShellCoupling coupling(*lattice, x, D, m.centre);
  coupling.initialize(x.data());
  test::randomise(*lattice, 23);

  // 2.3: at least two lattice nodes freed in a row along x in one step (a chain of freed nodes,
  // created in two layers).
  for (const double dx : {0.45, 2.3}) {
    std::vector<NodeType> before = lattice->node_types();
    std::vector<double> rho(static_cast<std::size_t>(grid.size()), 0.0);
    std::vector<Eigen::Vector3d> j(static_cast<std::size_t>(grid.size()), Eigen::Vector3d::Zero());
    for (Index n = 0; n < grid.size(); ++n) {
      if (lattice->node_type(n) != NodeType::FLUID) continue;
      rho[static_cast<std::size_t>(n)] = lattice->density(n);
      j[static_cast<std::size_t>(n)] = lattice->momentum(n);
    }
    m.shift.x() += dx;
    m.velocity = Eigen::Vector3d(0.02, 0.01, -0.01);
    m.omega = Eigen::Vector3d(0.001, 0.002, -0.003);
    apply(m, offsets, x, v);
    const CouplingStepReport r = coupling.prepare_step(x.data(), v.data());
    expect_classification(*lattice, x);

    // Layers of creation, reconstructed from the node types before and after the step (the rule
    // of Sec. II C as prepare_step() applies it): layer 1 = freed nodes with a fluid neighbour
    // that survived the step; layer m = the remaining freed nodes with a neighbour in a layer
    // < m. A layer's densities are taken before any of its nodes is converted, so a node of
    // layer m gets the mean density of its neighbours that were fluid then: the surviving old
    // fluid nodes (layer 0) and the nodes of layers 1 … m−1. For a node without an old fluid
    // neighbour (m ≥ 2) that is the mean over earlier created nodes only.
    constexpr int kNotFluid = std::numeric_limits<int>::max();
    std::vector<int> layer(static_cast<std::size_t>(grid.size()), kNotFluid);
    for (Index n = 0; n < grid.size(); ++n) {
      const auto u = static_cast<std::size_t>(n);
      if (before[u] == NodeType::FLUID && lattice->node_type(n) == NodeType::FLUID) layer[u] = 0;
    }
    int layers = 0;
    for (bool grew = true; grew;) {
      grew = false;
      const int next = layers + 1;
      for (Index n = 0; n < grid.size(); ++n) {
        const auto u = static_cast<std::size_t>(n);
        if (!(before[u] == NodeType::SOLID && lattice->node_type(n) == NodeType::FLUID) ||
            layer[u] != kNotFluid)
          continue;
        for (int i = 1; i < D3Q19::Q; ++i) {
          if (layer[static_cast<std::size_t>(grid.neighbour(n, i))] < next) {
            layer[u] = next;  // (< next: nodes assigned in this sweep do not count)
            grew = true;
            break;
          }
        }
      }
      if (grew) layers = next;
    }
    EXPECT_EQ(r.creation_layers, layers);

    // Destroyed: FLUID → SOLID, reported exactly (same ascending order of summation).
    MassMomentum destroyed;
    Index n_destroyed = 0, n_created = 0, n_inactivated = 0, n_second_layer = 0;
    MassMomentum created;
    double worst_density[2] = {0.0, 0.0};  // first layer, later layers
    for (Index n = 0; n < grid.size(); ++n) {
      const auto u = static_cast<std::size_t>(n);
      const NodeType now = lattice->node_type(n);
      if (before[u] == NodeType::FLUID && now == NodeType::SOLID) {
        ++n_destroyed;
        destroyed.mass += rho[u];
        destroyed.momentum += j[u];
      }
      if (before[u] == NodeType::SOLID && now == NodeType::INACTIVE) {
        ++n_inactivated;
        for (int i = 1; i < D3Q19::Q; ++i)
          EXPECT_NE(lattice->node_type(grid.neighbour(n, i)), NodeType::FLUID);
      }
      if (before[u] == NodeType::SOLID && now == NodeType::FLUID) {
        ++n_created;
        ASSERT_NE(layer[u], kNotFluid) << "a created node outside every creation layer";
        // Expected density: the mean over the neighbours fluid when its layer was created; the
        // densities of old nodes are those recorded before the step, of created nodes the
        // ρ = Σ f_i they were given (no step has run since).
        double sum = 0;
        int count = 0;
        for (int i = 1; i < D3Q19::Q; ++i) {
          const Index nb = grid.neighbour(n, i);
          const auto w = static_cast<std::size_t>(nb);
          if (layer[w] < layer[u]) {
            sum += layer[w] == 0 ? rho[w] : lattice->density(nb);
            ++count;
          }
        }
        ASSERT_GT(count, 0);
        if (layer[u] >= 2) ++n_second_layer;
        bool found = false;
        const Eigen::Vector3d vw = brute_eq13(grid.position(n), x, v, D, nullptr, &found);
        ASSERT_TRUE(found);
        std::array<double, D3Q19::Q> f{};
        lattice->get_distributions(n, f.data());
        const Moments mo = moments(f.data());
        const double err = std::abs(mo.density - sum / count);
        double& worst = worst_density[layer[u] >= 2 ? 1 : 0];
        worst = std::max(worst, err);
        EXPECT_LT(err, 2e-15) << "layer " << layer[u];  // see below
        EXPECT_LT((mo.momentum / mo.density - vw).norm(), 1e-15);  // Eq. (3) at v_wall
        // The node is at equilibrium: Π = ρ c_f² I + ρ v v (Eq. 4).
        const Eigen::Matrix3d pi = mo.density * D3Q19::cs2 * Eigen::Matrix3d::Identity() +
                                   mo.momentum * mo.momentum.transpose() / mo.density;
        EXPECT_LT((mo.momentum_flux - pi).cwiseAbs().maxCoeff(), 1e-15);
        created.mass += mo.density;
        created.momentum += mo.momentum;
      }
    }
    // ρ ≈ 1: the mean and Σ f_i of the new node's f_eq differ by round-off only (measured
    // max |error| ≤ 5.6e-16 = 2.5 ulp in both kinds of layer, printed below); bound 2e-15.
    // The densities are random (±5 % and ±10 % per f_i), so ρ_0 = 1 would miss by ~1e-2, as
    // would a 1 % error in the created density.
    std::printf("[ creation ] shift %.2f: max |rho - mean of the neighbours fluid at creation| = "
                "%.2e (first layer), %.2e (later layers)\n",
                dx, worst_density[0], worst_density[1]);
    EXPECT_EQ(r.destroyed, n_destroyed);
    EXPECT_EQ(r.created, n_created);
    EXPECT_EQ(r.inactivated, n_inactivated);
    EXPECT_GT(n_destroyed, 50);
    EXPECT_GT(n_created, 50);
    EXPECT_GT(n_inactivated, 50);  // outer surface: freed nodes with no fluid beside them
    EXPECT_GT(r.solidified, 50);   // outer surface: vacuum covered by the moving shell
    EXPECT_EQ(r.destroyed_total.mass, destroyed.mass);
    EXPECT_EQ(r.destroyed_total.momentum, destroyed.momentum);
    // Exact up to the re-summation of the f_i in moments().
    EXPECT_NEAR(r.created_total.mass, created.mass, 1e-14 * created.mass);
    EXPECT_LT((r.created_total.momentum - created.momentum).norm(), 1e-14);
    if (dx > 1.0) {
      EXPECT_GT(n_second_layer, 0) << "the chain case did not occur";
      EXPECT_GE(r.creation_layers, 2);
    }
    std::printf("[ creation ] shift %.2f: created %lld in %d layers (%lld without an old fluid "
                "neighbour), destroyed %lld, inactivated %lld, solidified %lld\n",
                dx, static_cast<long long>(n_created), r.creation_layers, static_cast<long long>(n_second_layer), static_cast<long long>(n_destroyed), static_cast<long long>(n_inactivated),
                static_cast<long long>(r.solidified));
    lattice->step();
  }
}

TEST(ShellCoupling, RefusesCutoffTooSmallForTheLattice) {
  const Grid grid(30, 30, 30);
  auto lattice = make_lattice(Kernel::Fast, grid, 1.0, kRelax);
  Motion m{Eigen::Vector3d(14.7, 15.2, 14.9)};
  const auto offsets = shell_offsets(10.0, 13.0);
  std::vector<double> x, v;
  apply(m, offsets, x, v);
  ShellCoupling coupling(*lattice, x, 0.4, m.centre);
  coupling.initialize(x.data());
  EXPECT_FALSE(coupling.unmapped_links().empty());
  try {
    coupling.prepare_step(x.data(), v.data());
    ADD_FAILURE() << "unmapped links were accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("D is too small"), std::string::npos) << e.what();
  }
}

// ---- 5. Verlet-list reuse ---------------------------------------------------------------------

TEST(ShellCoupling, VerletReuseIsBitIdenticalToRebuildingEveryStep) {
  const int steps = 10;
  const ShellRun reuse = run_shell(2, false, steps);
  const ShellRun fresh = run_shell(2, true, steps);
  for (int s = 0; s < steps; ++s) {
    const auto u = static_cast<std::size_t>(s);
    EXPECT_EQ(std::memcmp(reuse.forces[u].data(), fresh.forces[u].data(),
                          reuse.forces[u].size() * sizeof(double)),
              0)
        << "step " << s;
    ASSERT_EQ(reuse.wall_velocities[u].size(), fresh.wall_velocities[u].size());
    for (std::size_t l = 0; l < reuse.wall_velocities[u].size(); ++l)
      ASSERT_EQ(reuse.wall_velocities[u][l], fresh.wall_velocities[u][l]) << "step " << s;
    EXPECT_TRUE(fresh.reports[u].neighbour_lists_rebuilt);
  }
  // The reusing run rebuilt exactly when a node had moved more than skin/2 = 0.5 since the last
  // build: replay the displacement of the fastest node.
  const std::vector<Eigen::Vector3d> offsets = shell_offsets(10.0, 17.0);
  Motion m{Eigen::Vector3d(19.6, 20.3, 19.8)};
  std::vector<double> x, v, built;
  apply(m, offsets, built, v);
  int rebuilds = 0, reused_with_new_links = 0;
  for (int s = 0; s < steps; ++s) {
    const double t = s + 1.0;
    m.strain = 0.012 * std::sin(0.7 * t);
    m.shift = Eigen::Vector3d(0.09 * t, -0.04 * t, 0.02 * t);
    apply(m, offsets, x, v);
    double max_d = 0;
    for (std::size_t j = 0; j < offsets.size(); ++j)
      max_d = std::max(max_d, (at(x, j) - at(built, j)).norm());
    const CouplingStepReport& rep = reuse.reports[static_cast<std::size_t>(s)];
    std::printf("[ verlet ] step %d: max displacement %.3f, rebuilt %d, new links %lld of %lld\n",
                s, max_d, int(rep.neighbour_lists_rebuilt), static_cast<long long>(rep.new_links),
                static_cast<long long>(rep.boundary_links));
    // Rebuilt iff a node moved more than skin/2 = 0.5 since the last build.
    EXPECT_EQ(rep.neighbour_lists_rebuilt, max_d > 0.5)
        << "step " << s << ", max displacement " << max_d;
    if (rep.neighbour_lists_rebuilt) {
      built = x;
      ++rebuilds;
    } else if (rep.new_links > 0) {
      ++reused_with_new_links;
    }
  }
  EXPECT_GE(rebuilds, 1);
  EXPECT_LE(rebuilds, 4);
  EXPECT_GE(reused_with_new_links, 3);  // the incremental path (lists for new links only) ran
}

// ---- 6. mass and momentum balance -----------------------------------------------------------------

TEST(ShellCoupling, MassAndMomentumBalanceOfOscillatingShell) {
  const Grid grid(36, 36, 36);
  auto lattice = make_lattice(Kernel::Fast, grid, 1.0, RelaxationParameters{-1.2, -0.9});
  const double D = 4.0;
  Motion m{Eigen::Vector3d(17.6, 18.3, 17.8)};
  const auto offsets = shell_offsets(9.0, 9.0 + D + 2.0);
  std::vector<double> x, v, f(3 * offsets.size());
  apply(m, offsets, x, v);
  ShellCoupling coupling(*lattice, x, D, m.centre, 0.6);
  coupling.initialize(x.data());
  test::randomise(*lattice, 41);
  Index created = 0, destroyed = 0;
  double worst_mass = 0, worst_momentum = 0, worst_rest = 0;
  for (int s = 0; s < 12; ++s) {
    const double t = s + 1.0, w = 2 * M_PI / 8.0;  // period 8 steps, amplitude 0.3 at r = 9
    m.strain = (0.3 / 9.0) * std::sin(w * t);
    m.strain_rate = (0.3 / 9.0) * w * std::cos(w * t);
    m.omega = Eigen::Vector3d(0.0, 0.002, 0.0);
    apply(m, offsets, x, v);
    const double m0 = lattice->total_mass();
    const Eigen::Vector3d p0 = lattice->total_momentum();
    const CouplingStepReport r = coupling.prepare_step(x.data(), v.data());
    created += r.created;
    destroyed += r.destroyed;
    lattice->step();
    coupling.spread_forces(f.data());
    const double m1 = lattice->total_mass();
    const Eigen::Vector3d p1 = lattice->total_momentum();
    // Mass: Δ M = created − destroyed + Σ_b −2 ρ_0 a_i e_i·v_b / c_f² (Eq. 12).
    const double mass_residual =
        (m1 - m0) - (r.created_total.mass - r.destroyed_total.mass + r.bounce_back_mass);
    // Momentum: Δ P = created − destroyed − Σ_b F̄_b − Σ_b 2 ρ_0 a_i e_i (Eqs. 14, 15).
    const Eigen::Vector3d fbar = lattice->total_boundary_force();
    const Eigen::Vector3d momentum_residual =
        (p1 - p0) - (r.created_total.momentum - r.destroyed_total.momentum - fbar -
                     r.rest_momentum);
    double force_scale = 0, rest_scale = 0, momentum_scale = 0;
    for (const BoundaryLink& l : lattice->boundary_links()) {
      force_scale += l.force.norm();
      rest_scale += 2.0 * D3Q19::a[static_cast<std::size_t>(l.direction)] *
                    (l.direction <= 6 ? 1.0 : std::sqrt(2.0));
    }
    for (Index n = 0; n < grid.size(); ++n)
      if (lattice->node_type(n) == NodeType::FLUID) momentum_scale += lattice->momentum(n).norm();
    worst_mass = std::max(worst_mass, std::abs(mass_residual) / m1);
    worst_momentum =
        std::max(worst_momentum, momentum_residual.norm() / (force_scale + momentum_scale));
    worst_rest = std::max(worst_rest, r.rest_momentum.norm() / rest_scale);
    // Node forces sum to the link forces.
    Eigen::Vector3d nodes = Eigen::Vector3d::Zero();
    for (std::size_t j = 0; j < offsets.size(); ++j) nodes += at(f, j);
    EXPECT_LT((nodes - fbar).norm(), 1e-12 * force_scale);
  }
  // Round-off of sums over the ~3000 fluid nodes (and ~19 f_i each): ~√N ε ≈ 6e-15 relative.
  // Measured: mass 6.6e-15, momentum 7.0e-16, rest-momentum sum 3.2e-17; bounds 3e-14, 5e-15,
  // 3e-16 (4.5×, 7×, 10×).
  EXPECT_LT(worst_mass, 3e-14);
  EXPECT_LT(worst_momentum, 5e-15);
  EXPECT_LT(worst_rest, 3e-16);  // Σ 2ρ0 a_i e_i vanishes for a closed region (see header)
  EXPECT_GT(created, 0);
  EXPECT_GT(destroyed, 0);
  std::printf("[ balance ] max relative residuals: mass %.2e, momentum %.2e, rest-momentum sum "
              "%.2e; created %lld, destroyed %lld\n",
              worst_mass, worst_momentum, worst_rest, static_cast<long long>(created),
              static_cast<long long>(destroyed));
}

// ---- performance (run explicitly: --gtest_also_run_disabled_tests) ---------------------------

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
