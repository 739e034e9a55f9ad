#pragma once
/// @file wall_force.hpp
/// The walls of paper Sec. III B–C: a plane x = r_{x,w} (the yz plane of the paper) acting on
/// every LSM node through its x coordinate r_x alone (the fluid is inside the shell and never
/// sees the wall). d = r_x − r_{x,w} is the node's distance from the wall; the wall lies on the
/// −x side of the shell and pushes towards +x.
///
/// HARD, Eq. (18): F_x = ε exp(−d/σ) for r_x < cutoff, 0 above (paper: r_{x,w} = −58, σ = 0.2,
///   cutoff −56, amplitude 1; ε is the amplitude, 1 by default, so the default is Eq. (18) as
///   printed). Potential U = εσ [exp(−d/σ) − exp(−d_c/σ)] (d_c = cutoff − r_{x,w}), shifted to be
///   continuous at the cutoff; the force still jumps there by ε e^{−d_c/σ} (e^{−10} = 4.5e-5 for
///   the paper's values). Energy effect of the jump: a node crossing the cutoff gains or loses at
///   most ε e^{−d_c/σ} |Δr_x| per crossing step (≈ 1e-6 at |v_x| = 0.02), and the shift moves the
///   potential by εσ e^{−10} = 9.1e-6 per node in range. Contact: r_x < cutoff (a node the wall
///   acts on). U'' = F/σ grows without bound with penetration.
///
/// ADHESIVE, Eq. (19): the Lennard-Jones force F_x = −dU/dd = (24ε/d)[2(σ/d)^12 − (σ/d)^6] of
///   U = 4ε[(σ/d)^12 − (σ/d)^6], acting while the node is inside the repulsive range
///   (r_x < r_{x,c} = r_{x,w} + 2^{1/6}σ, the minimum of U) or moving away (v_x > 0), zero for a
///   node outside that range moving towards the wall. (The paper's sentence after Eq. (19) swaps
///   "attractive" and "repulsive"; the equation counts: F > 0, repulsive, for r_x < r_{x,c}.)
///   `cutoff` cuts the attractive tail: F = 0 for r_x ≥ cutoff (paper's −56 = r_{x,w} + 2.5σ at
///   σ = 0.8; +inf for no cut). The force jumps by |F(d_c)| = 0.039 ε/σ at a 2.5σ cut, and the
///   escape work of one node, U(d_c) − U(r_c) = ε(1 − 0.0163), is 1.6 % below the uncut ε.
///   Wall energy of an active node W = U(d) − U(d_{r_c}) = U + ε (≥ 0: zero for a node at rest at
///   the minimum, so it counts the compression of the repulsive core plus the adhesion work done
///   on nodes pulling away); 0 for inactive nodes. W jumps when a node switches (turns towards
///   the wall outside r_{x,c}, or leaves past the cut): that is the adhesion energy the
///   velocity switch dissipates, at most ε per node. Contact: r_x < r_{x,c}.
///
/// Velocity of the switch: inside velocity Verlet the force at r(t+Δt) is evaluated before the
/// kick that gives v(t+Δt), so the switch uses the half-step velocity v(t+Δt/2) = (r(t+Δt) −
/// r(t))/Δt: exactly the direction of the last drift ("moving away" = the last move increased
/// r_x). It is the only velocity available without making the step implicit, and it is a
/// deterministic function of the state the run (and a restart) carries.
#include <cmath>
#include <string>

namespace lbmlsm::solid {

/// One wall, Eqs. (18)–(19). All functions take the node's x coordinate (and for the switch of
/// Eq. (19) its x velocity); they are pure and cheap (one exp, or a few multiplies).
class WallForce {
 public:
  enum class Kind { kHard, kAdhesive };

  /// Throws lbmlsm::Error unless σ > 0, ε ≥ 0 (> 0 for HARD), all finite except cutoff = +inf,
  /// and cutoff > r_{x,w} (HARD) or cutoff > r_{x,c} (ADHESIVE: the cut may not remove any of
  /// the repulsive core).
  WallForce(Kind kind, double position, double sigma, double epsilon, double cutoff);

  Kind kind() const { return kind_; }
  double position() const { return position_; }  ///< r_{x,w}
  double sigma() const { return sigma_; }        ///< σ
  double epsilon() const { return epsilon_; }    ///< ε (HARD: the amplitude of Eq. 18)
  double cutoff() const { return cutoff_; }      ///< no force for r_x ≥ cutoff
  /// r_{x,c} = r_{x,w} + 2^{1/6}σ for ADHESIVE (the minimum of U); cutoff for HARD.
  double contact_limit() const { return contact_limit_; }

  /// F_x on a node at r_x moving with (half-step) velocity v_x.
  double force(double rx, double vx) const {
    if (!(rx < cutoff_)) return 0.0;
    const double d = rx - position_;
    if (kind_ == Kind::kHard) return epsilon_ * std::exp(-d / sigma_);
    if (!(rx < contact_limit_) && !(vx > 0.0)) return 0.0;
    const double s2 = (sigma_ / d) * (sigma_ / d);
    const double s6 = s2 * s2 * s2;
    return 24.0 * epsilon_ / d * s6 * (2.0 * s6 - 1.0);
  }
  /// True if a node at r_x whose last force evaluation gave `force` feels the wall (for
  /// ADHESIVE outside r_{x,c} the switch is read from that force: attractive ⇔ active).
  bool active(double rx, double force) const {
    return rx < cutoff_ && (kind_ == Kind::kHard || rx < contact_limit_ || force != 0.0);
  }
  /// Wall energy W of one node (see the file comment); `is_active` from active().
  double energy(double rx, bool is_active) const;
  /// U''(r_x) of the acting potential (ADHESIVE: of the Lennard-Jones U, switch ignored), 0 for
  /// r_x ≥ cutoff; may be negative in the attractive tail. Infinite for d ≤ 0 (ADHESIVE).
  double curvature(double rx) const;
  /// True if r_x is in contact: r_x < contact_limit().
  bool in_contact(double rx) const { return rx < contact_limit_; }
  /// "ADHESIVE wall at r_x,w = -58 (sigma = 0.8, epsilon = 1, cutoff = -56)".
  std::string describe() const;

 private:
  Kind kind_;
  double position_, sigma_, epsilon_, cutoff_;
  double contact_limit_;
  double energy_shift_;  // HARD: εσ exp(−d_c/σ); ADHESIVE: U(r_{x,c}) = −ε
};

}  // namespace lbmlsm::solid
