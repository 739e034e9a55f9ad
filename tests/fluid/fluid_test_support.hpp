#pragma once
/// @file fluid_test_support.hpp
/// Helpers shared by the fluid tests: kernel factory, random states, comparisons.
#include <array>
#include <cmath>
#include <memory>
#include <random>
#include <string>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/fluid/collision.hpp"
#include "lbmlsm/fluid/fast_fluid_lattice.hpp"
#include "lbmlsm/fluid/fluid_lattice.hpp"
#include "lbmlsm/fluid/reference_fluid_lattice.hpp"

namespace lbmlsm::fluid::test {

/// Which kernel a parametrised test runs on.
enum class Kernel { Reference, Fast };

inline std::string kernel_label(Kernel k) {
  return k == Kernel::Reference ? "Reference" : "Fast";
}

inline std::unique_ptr<FluidLattice> make_lattice(Kernel kernel, const Grid& grid, double rho0,
                                                  const RelaxationParameters& relaxation) {
  if (kernel == Kernel::Reference) {
    return std::make_unique<ReferenceFluidLattice>(grid, rho0, relaxation);
  }
  return std::make_unique<FastFluidLattice>(grid, rho0, relaxation);
}

/// A non-equilibrium random distribution around f_eq(ρ_0, v) with |v| ~ 0.05 and ±10 % noise
/// on every f_i: all nine kinetic modes and all stresses are excited.
inline std::array<double, D3Q19::Q> random_distribution(std::mt19937_64& rng, double rho0) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::array<double, D3Q19::Q> f{};
  const Eigen::Vector3d v(0.05 * u(rng), 0.05 * u(rng), 0.05 * u(rng));
  const double rho = rho0 * (1.0 + 0.05 * u(rng));
  equilibrium(rho, v, f.data());
  for (double& x : f) x *= 1.0 + 0.1 * u(rng);
  return f;
}

/// Fills every FLUID node with random_distribution().
inline void randomise(FluidLattice& lattice, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  for (Index n = 0; n < lattice.grid().size(); ++n) {
    if (lattice.node_type(n) != NodeType::FLUID) continue;
    const auto f = random_distribution(rng, lattice.reference_density());
    lattice.set_distributions(n, f.data());
  }
}

/// max over fluid nodes and directions |f_a − f_b|, divided by max |f_b|.
inline double relative_difference(const FluidLattice& a, const FluidLattice& b) {
  double diff = 0.0, scale = 0.0;
  std::array<double, D3Q19::Q> fa{}, fb{};
  for (Index n = 0; n < a.grid().size(); ++n) {
    if (a.node_type(n) != NodeType::FLUID) continue;
    a.get_distributions(n, fa.data());
    b.get_distributions(n, fb.data());
    for (int i = 0; i < D3Q19::Q; ++i) {
      diff = std::max(diff,
                      std::abs(fa[static_cast<std::size_t>(i)] - fb[static_cast<std::size_t>(i)]));
      scale = std::max(scale, std::abs(fb[static_cast<std::size_t>(i)]));
    }
  }
  return diff / scale;
}

/// Least-squares slope of y(x).
template <typename Vector>
double fit_slope(const Vector& x, const Vector& y) {
  const double n = static_cast<double>(x.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    sx += x[k];
    sy += y[k];
    sxx += x[k] * x[k];
    sxy += x[k] * y[k];
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

}  // namespace lbmlsm::fluid::test
