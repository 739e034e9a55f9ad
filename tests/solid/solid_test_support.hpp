#pragma once
/// @file solid_test_support.hpp
/// Small helpers shared by the lbmlsm::solid tests.
#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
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

/// The 18 spring offsets of the {100}+{110} network (paper Sec. II B), written out here
/// independently of SpringNetwork::slot_offsets() so that the oracles below share no code with
/// the solver: the 6 nearest and the 12 next-nearest neighbours of the simple-cubic lattice.
inline std::vector<Eigen::Vector3i> spring_offsets() {
  std::vector<Eigen::Vector3i> offsets;
  for (int i = -1; i <= 1; ++i)
    for (int j = -1; j <= 1; ++j)
      for (int k = -1; k <= 1; ++k) {
        const int n2 = i * i + j * j + k * k;
        if (n2 == 1 || n2 == 2) offsets.emplace_back(i, j, k);
      }
  return offsets;  // 6 + 12
}

/// Site -> index of `sites` (a std::map: slow, simple, independent of the solver's lookup).
inline std::map<std::array<int, 3>, int> site_index(const std::vector<Eigen::Vector3i>& sites) {
  std::map<std::array<int, 3>, int> index;
  for (std::size_t n = 0; n < sites.size(); ++n)
    index[{sites[n].x(), sites[n].y(), sites[n].z()}] = static_cast<int>(n);
  return index;
}

/// Dense dynamical matrix D = K/M (3N x 3N, row 3i + alpha) of the network on `sites`, linearised
/// about the rest state: each bond (i, j) of unit direction n adds the energy
/// (k/2)(n.(u_j - u_i))^2, with k = 2E/5 and M = rho_s (Sec. II B, dx = 1). Assembled here from
/// the paper's definitions, without the solver's code. For small networks only (dense storage).
inline Eigen::MatrixXd dense_dynamical_matrix(const std::vector<Eigen::Vector3i>& sites,
                                              double young_modulus, double density) {
  const double k = 2.0 * young_modulus / 5.0;
  const double m = density;
  const auto index = site_index(sites);
  const Eigen::Index n = static_cast<Eigen::Index>(sites.size());
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(3 * n, 3 * n);
  for (Eigen::Index i = 0; i < n; ++i) {
    for (const Eigen::Vector3i& e : spring_offsets()) {
      const Eigen::Vector3i s = sites[i] + e;
      const auto it = index.find({s.x(), s.y(), s.z()});
      if (it == index.end()) continue;
      const Eigen::Index j = it->second;
      const Eigen::Vector3d u = e.cast<double>().normalized();
      const Eigen::Matrix3d block = (k / m) * u * u.transpose();
      // Visited from both ends: only the rows of i here (the j rows come from j's visit).
      D.block<3, 3>(3 * i, 3 * i) += block;
      D.block<3, 3>(3 * i, 3 * j) -= block;
    }
  }
  return D;
}

/// Prints a measured figure in a greppable form ("[measured] ...").
#define LBMLSM_REPORT(...)                  \
  do {                                      \
    std::printf("[measured] " __VA_ARGS__); \
    std::printf("\n");                      \
    std::fflush(stdout);                    \
  } while (false)

}  // namespace lbmlsm::solid::test
