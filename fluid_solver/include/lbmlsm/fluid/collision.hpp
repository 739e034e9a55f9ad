#pragma once
/// @file collision.hpp
/// Direct, unoptimised formulas of the paper's LBM (Eqs. 2–6) on the 19 values of one node.
/// They are the oracle for the kernels and are used where speed does not matter.
#include <Eigen/Core>

#include "lbmlsm/fluid/relaxation.hpp"

namespace lbmlsm::fluid {

/// The hydrodynamic moments of Eq. (2).
struct Moments {
  double density = 0.0;                                     ///< ρ = Σ f_i
  Eigen::Vector3d momentum = Eigen::Vector3d::Zero();       ///< j = Σ f_i e_i = ρ v
  Eigen::Matrix3d momentum_flux = Eigen::Matrix3d::Zero();  ///< Π = Σ f_i e_i e_i
};

/// Moments of Eq. (2) of the 19 values f[0..18].
Moments moments(const double* f);

/// Equilibrium distribution of Eq. (3): f_eq[i] = ρ a_i [1 + v·e_i/c_f² + vv:(e_i e_i − c_f² I)/(2
/// c_f⁴)].
void equilibrium(double density, const Eigen::Vector3d& velocity, double* f_eq);

/// Ladd's collision, Eqs. (5)–(6), written exactly as in the paper: from the moments of f it
/// forms Π^neq = Π − (ρ c_f² I + ρvv), relaxes its deviatoric part with (1+λ) and its trace with
/// (1+λ_B) (Eq. 5), and rebuilds f* from ρ, j and ρvv + Π^neq* (Eq. 6). The nine kinetic modes
/// are absent from Eq. (6): their eigenvalue is −1 (Appendix A).
/// f and f_post may alias.
void collide(const double* f, const RelaxationParameters& relaxation, double* f_post);

}  // namespace lbmlsm::fluid
