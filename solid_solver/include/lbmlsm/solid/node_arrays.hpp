#pragma once
/// @file node_arrays.hpp
/// Structure-of-arrays storage for one 3-vector per lattice-spring node (positions, velocities,
/// accelerations, forces). SoA rather than an array of Eigen::Vector3d so that the per-node loops
/// of the lattice spring model (paper Sec. II B, Eqs. 9–11) stream contiguous doubles.
#include <cstddef>
#include <vector>

namespace lbmlsm::solid {

/// One 3-vector per node, stored as three separate component arrays of equal length.
struct NodeArrays {
  std::vector<double> x;  ///< x components, one per node
  std::vector<double> y;  ///< y components, one per node
  std::vector<double> z;  ///< z components, one per node

  /// Resizes all three component arrays to n nodes (new entries are zero).
  void resize(std::size_t n);
  /// Number of nodes (the common length of x, y and z).
  std::size_t size() const;
  /// Sets every component of every node to v.
  void fill(double v);
};

}  // namespace lbmlsm::solid
