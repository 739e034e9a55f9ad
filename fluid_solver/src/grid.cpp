#include "lbmlsm/fluid/grid.hpp"

#include <limits>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/fluid/d3q19.hpp"

namespace lbmlsm::fluid {

namespace {
int wrap(int c, int n) {
  c %= n;
  return c < 0 ? c + n : c;
}
}  // namespace

Grid::Grid(int nx, int ny, int nz, const Eigen::Vector3d& origin)
    : n_{nx, ny, nz}, size_(0), origin_(origin) {
  LBMLSM_CHECK(nx >= 1 && ny >= 1 && nz >= 1,
               "lattice dimensions " << nx << " x " << ny << " x " << nz << " must all be >= 1");
  size_ = Index{nx} * Index{ny} * Index{nz};
  // The fast kernel stores 19 rows of (padded) size nodes in one array.
  LBMLSM_CHECK(size_ < std::numeric_limits<Index>::max() / (4 * D3Q19::Q),
               "lattice " << nx << " x " << ny << " x " << nz << " is too large");
}

Index Grid::index(int x, int y, int z) const {
  LBMLSM_ASSERT(x >= 0 && x < n_[0] && y >= 0 && y < n_[1] && z >= 0 && z < n_[2]);
  return Index{x} + Index{n_[0]} * (Index{y} + Index{n_[1]} * Index{z});
}

Index Grid::wrapped_index(int x, int y, int z) const {
  return index(wrap(x, n_[0]), wrap(y, n_[1]), wrap(z, n_[2]));
}

std::array<int, 3> Grid::coordinates(Index node) const {
  LBMLSM_ASSERT(node >= 0 && node < size_);
  const Index row = node / n_[0];
  return {static_cast<int>(node % n_[0]), static_cast<int>(row % n_[1]),
          static_cast<int>(row / n_[1])};
}

Eigen::Vector3d Grid::position(Index node) const {
  const auto c = coordinates(node);
  return origin_ + Eigen::Vector3d(c[0], c[1], c[2]);
}

Index Grid::neighbour(Index node, int direction) const {
  const auto c = coordinates(node);
  const auto& e = D3Q19::e[static_cast<std::size_t>(direction)];
  return wrapped_index(c[0] + e[0], c[1] + e[1], c[2] + e[2]);
}

}  // namespace lbmlsm::fluid
