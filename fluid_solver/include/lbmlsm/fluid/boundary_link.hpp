#pragma once
/// @file boundary_link.hpp
/// One fluid–wall link of the link bounce-back rule (paper Sec. II C, Eqs. 12, 14, 15).
#include <Eigen/Core>

#include "lbmlsm/fluid/grid.hpp"

namespace lbmlsm::fluid {

/// A link from a FLUID node r in direction e_i to a non-fluid node r + e_i. Its boundary node
/// sits half-way, at r_b = r + e_i/2 (Fig. 1).
///
/// The caller writes `wall_velocity` (v_b of Eq. 12) before a step; the step writes `force`
/// (F̄_b of Eq. 15, the momentum exchanged at t + 1/2 minus the equilibrium-pressure part).
struct BoundaryLink {
  Index node = 0;       ///< the fluid node r
  int direction = 0;    ///< the D3Q19 direction i pointing into the wall
  Index wall_node = 0;  ///< the SOLID or INACTIVE node r + e_i
  Eigen::Vector3d midpoint = Eigen::Vector3d::Zero();       ///< r_b = r + e_i/2 (scene coordinates)
  Eigen::Vector3d wall_velocity = Eigen::Vector3d::Zero();  ///< v_b(r_b), input of Eq. (12)
  Eigen::Vector3d force = Eigen::Vector3d::Zero();          ///< F̄_b(r_b, t + 1/2), Eq. (15)
};

}  // namespace lbmlsm::fluid
