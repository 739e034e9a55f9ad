#pragma once
/// @file fluid_moments.hpp
/// The moments of Eq. (2) summed over the FLUID nodes, and the guards' per-node extremes, from
/// one pass over the distributions (FluidLattice::fluid_moments()).
#include <Eigen/Core>
#include <cmath>
#include <limits>

#include "lbmlsm/fluid/grid.hpp"

namespace lbmlsm::fluid {

/// Sums and extremes over the FLUID nodes, from ρ = Σ_i f_i and j = Σ_i f_i e_i (Eq. 2) of each
/// node. What the observables report and what the guards (FluidGuards) test, in one reading.
///
/// Nodes whose ρ or |j|² is not finite are left out of every sum and extreme; the first of them
/// (lowest index) is non_finite_node.
///
/// Summation order (the same for every kernel and thread count, so the result is bit-identical
/// for any OMP_NUM_THREADS): per node, ρ and each component of j are sums over i = 0..18 in
/// order (ρ = ((f_0 + f_1) + f_2) + …; j_x adds the f_i with e_ix ≠ 0, in order of i, with their
/// sign); the nodes are summed in index order within fixed blocks of kBlock lattice nodes
/// (block b holds nodes [b·kBlock, (b+1)·kBlock)), and the block sums in block order. Ties of
/// the extremes go to the lowest node index.
struct FluidMoments {
  /// Lattice nodes per summation block (fixed by the lattice, not by the thread count).
  static constexpr Index kBlock = 4096;

  Index fluid_nodes = 0;       ///< FLUID nodes with finite ρ and |j|² (the ones summed)
  double mass = 0.0;           ///< Σ ρ
  Eigen::Vector3d momentum = Eigen::Vector3d::Zero();  ///< Σ j
  double kinetic_energy = 0.0; ///< Σ |j|² / (2ρ)
  double abs_mass = 0.0;       ///< Σ |ρ| (the round-off scale of the mass sum)
  double min_density = std::numeric_limits<double>::infinity();  ///< min ρ
  Index min_density_node = -1;
  double max_u2 = -1.0;        ///< max |u|² = |j|²/ρ² over nodes with ρ > 0 (0 where ρ ≤ 0)
  Index max_u2_node = -1;
  Index non_finite_node = -1;  ///< first FLUID node with non-finite ρ or |j|², or −1

  /// Adds one node (the per-node step of the block sum). Inline: the reference and the fast
  /// kernel share the definition of what one node contributes, not how they find the f_i.
  void add_node(Index node, double rho, double jx, double jy, double jz) {
    const double j2 = jx * jx + jy * jy + jz * jz;
    add_node(node, rho, jx, jy, jz, j2, 0.5 * j2 / rho, rho > 0 ? j2 / (rho * rho) : 0.0);
  }
  /// The same with |j|², |j|²/(2ρ) and |u|² precomputed (by the same formulas, as above).
  void add_node(Index node, double rho, double jx, double jy, double jz, double j2, double ke,
                double u2) {
    if (!(std::isfinite(rho) && std::isfinite(j2))) {
      if (non_finite_node < 0) non_finite_node = node;
      return;
    }
    ++fluid_nodes;
    mass += rho;
    momentum.x() += jx;
    momentum.y() += jy;
    momentum.z() += jz;
    kinetic_energy += ke;
    abs_mass += std::abs(rho);
    if (rho < min_density) min_density = rho, min_density_node = node;
    if (u2 > max_u2) max_u2 = u2, max_u2_node = node;
  }
  /// Appends the sums of a later block (block order: `later` holds higher node indices).
  void add_block(const FluidMoments& later) {
    fluid_nodes += later.fluid_nodes;
    mass += later.mass;
    momentum.x() += later.momentum.x();
    momentum.y() += later.momentum.y();
    momentum.z() += later.momentum.z();
    kinetic_energy += later.kinetic_energy;
    abs_mass += later.abs_mass;
    if (later.min_density < min_density)
      min_density = later.min_density, min_density_node = later.min_density_node;
    if (later.max_u2 > max_u2) max_u2 = later.max_u2, max_u2_node = later.max_u2_node;
    if (non_finite_node < 0) non_finite_node = later.non_finite_node;
  }
};

}  // namespace lbmlsm::fluid
