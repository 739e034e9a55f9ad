#pragma once
/// @file solid_test_support.hpp
/// Small helpers shared by the lbmlsm::solid tests.
#include <Eigen/Core>
#include <cstdio>
#include <random>
#include <vector>

#include "lbmlsm/solid/node_arrays.hpp"

namespace lbmlsm::solid::test {

/// Sites of an nx × ny × nz block of the simple-cubic lattice, (0,0,0) .. (nx−1, ny−1, nz−1),
/// in lexicographic order.
inline std::vector<Eigen::Vector3i> box_sites(int nx, int ny, int nz) {
  std::vector<Eigen::Vector3i> sites;
  sites.reserve(static_cast<std::size_t>(nx) * ny * nz);
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k) sites.emplace_back(i, j, k);
  return sites;
}

/// positions + uniform random displacement in [−amplitude, amplitude) per component.
inline NodeArrays perturbed(const NodeArrays& positions, double amplitude, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-amplitude, amplitude);
  NodeArrays p = positions;
  for (std::size_t i = 0; i < p.size(); ++i) {
    p.x[i] += u(rng);
    p.y[i] += u(rng);
    p.z[i] += u(rng);
  }
  return p;
}

/// Prints a measured figure in a greppable form ("[measured] ...").
#define LBMLSM_REPORT(...)                  \
  do {                                      \
    std::printf("[measured] " __VA_ARGS__); \
    std::printf("\n");                      \
    std::fflush(stdout);                    \
  } while (false)

}  // namespace lbmlsm::solid::test
