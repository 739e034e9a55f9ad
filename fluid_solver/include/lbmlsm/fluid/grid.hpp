#pragma once
/// @file grid.hpp
/// The fixed Cartesian LBM lattice: dimensions, node numbering and periodic neighbours.
#include <Eigen/Core>
#include <array>
#include <cstdint>

namespace lbmlsm::fluid {

/// Node index: x fastest, then y, then z (index = x + nx·(y + ny·z)).
using Index = std::int64_t;

/// A box of nx × ny × nz nodes, periodic in all three directions, with Δx = 1 (paper Sec. II A).
///
/// Walls and the vacuum around a shell are made with SOLID / INACTIVE nodes (NodeType), so the
/// lattice itself needs no other boundary kind. Node (x, y, z) sits at position
/// origin + (x, y, z) in the caller's (scene) coordinates.
class Grid {
 public:
  /// @throws lbmlsm::Error unless every dimension is ≥ 1 and the node count fits an Index.
  Grid(int nx, int ny, int nz, const Eigen::Vector3d& origin = Eigen::Vector3d::Zero());

  int nx() const { return n_[0]; }
  int ny() const { return n_[1]; }
  int nz() const { return n_[2]; }
  /// Dimensions {nx, ny, nz}.
  const std::array<int, 3>& dimensions() const { return n_; }
  /// Total number of nodes nx·ny·nz.
  Index size() const { return size_; }
  /// Position of node (0, 0, 0).
  const Eigen::Vector3d& origin() const { return origin_; }

  /// Index of node (x, y, z); coordinates must lie in the box (checked in debug builds).
  Index index(int x, int y, int z) const;
  /// Index of node (x, y, z) after periodic wrapping of any integer coordinates.
  Index wrapped_index(int x, int y, int z) const;
  /// Integer coordinates of a node.
  std::array<int, 3> coordinates(Index node) const;
  /// Position origin + (x, y, z) of a node.
  Eigen::Vector3d position(Index node) const;
  /// The periodic neighbour r + e_i of `node` (D3Q19 direction i).
  Index neighbour(Index node, int direction) const;

 private:
  std::array<int, 3> n_;
  Index size_;
  Eigen::Vector3d origin_;
};

}  // namespace lbmlsm::fluid
