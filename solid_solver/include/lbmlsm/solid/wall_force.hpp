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
///   Energy: the switch makes the attractive part dissipative. Outside r_{x,c} the force acts
///   only on a node moving away, and then it pulls back, so its work F_x v_x is never positive:
///   it is the adhesion loss ("tackiness"), at most U(d_c) − U(r_c) ≤ ε per node that escapes.
///   Inside r_{x,c} the force is conservative, with the potential W = U(d) − U(d_c,min) = U + ε
///   (≥ 0, zero at the minimum). So the wall energy is W = U + ε for r_x < r_{x,c}, 0 above, and
///   kinetic + elastic + W is continuous (W → 0 at r_{x,c}) and never increases except by
///   velocity Verlet's O(Δt²) error. Contact: r_x < r_{x,c}.
///
/// Velocity of the switch: inside velocity Verlet the force at r(t+Δt) is evaluated before the
/// kick that gives v(t+Δt), so the switch uses the half-step velocity v(t+Δt/2) = (r(t+Δt) −
/// r(t))/Δt: exactly the direction of the last drift ("moving away" = the last move increased
/// r_x). It is the only velocity available without making the step implicit, and it is a
/// deterministic function of the state the run (and a restart) carries.
#include <algorithm>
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
    return lennard_jones(rx);
  }
  /// Wall energy W of one node (see the file comment): HARD εσ[exp(−d/σ) − exp(−d_c/σ)] below
  /// the cutoff; ADHESIVE U + ε below r_{x,c}; 0 elsewhere.
  double energy(double rx) const;
  /// U''(r_x) of the acting potential (ADHESIVE: of the Lennard-Jones U, switch ignored), 0 for
  /// r_x ≥ cutoff; may be negative in the attractive tail. Infinite for d ≤ 0 (ADHESIVE).
  double curvature(double rx) const;
  /// The force as velocity Verlet applies it over one step Δt to a node of mass M
  /// (stop = M/Δt) on which the other forces (springs, fluid) sum to `other` = G: the impulse
  /// of the continuous-time (Filippov) solution of Eq. (19) over the step, G held constant.
  /// Outside r_{x,c} the attraction F acts only while the node moves away, so it can stop the
  /// node and hold it ("sticking", while |F| > G > 0) but never push it towards the wall:
  ///   v_x > 0: still moving away at the end (v_x + (F + G)/stop ≥ 0): F; else it stops at
  ///     τ = M v_x/|F + G| and then stays stuck if G > 0 (impulse −M v_x − GΔt, i.e. force
  ///     −stop·v_x − G) or moves towards the wall with the force off (force F τ/Δt);
  ///   v_x ≤ 0: G > 0 turns it round after τ₀ = M|v_x|/G; for the rest of the step the force is
  ///     F (if |F| < G) or −G (stuck), times the fraction (Δt − τ₀)/Δt; 0 if τ₀ ≥ Δt or G ≤ 0.
  /// This is continuous in v_x and G (so round-off cannot flip a switch: without it the sign of
  /// a ±1e-20 velocity of a stuck node decided the force), and never does positive work. A plain
  /// evaluation of force(r_x, v_x) instead lets a stuck node chatter around v_x = 0, each
  /// reversal doing work ≈ F²Δt²/2M: +4.6 % of the paper shell's energy in 350 steps.
  /// HARD and the repulsive core: force(r_x, v_x).
  double force(double rx, double vx, double other, double stop) const {
    if (kind_ == Kind::kHard || rx < contact_limit_ || !(rx < cutoff_)) return force(rx, vx);
    const double f = lennard_jones(rx);  // ≤ 0 outside r_{x,c}
    const double g = other;
    if (vx > 0.0) {
      if (vx + (f + g) / stop >= 0.0) return f;
      if (g > 0.0) return -stop * vx - g;
      return -stop * vx * (f / (f + g));  // f + g < 0
    }
    if (!(g > 0.0) || vx + g / stop <= 0.0) return 0.0;
    const double rest = (g + stop * vx) / g;  // (Δt − τ₀)/Δt in (0, 1]
    return (f + g <= 0.0 ? -g : f) * rest;
  }
  /// True if r_x is in contact: r_x < contact_limit().
  bool in_contact(double rx) const { return rx < contact_limit_; }
  /// "ADHESIVE wall at r_x,w = -58 (sigma = 0.8, epsilon = 1, cutoff = -56)".
  std::string describe() const;

 private:
  double lennard_jones(double rx) const {  // −dU/dd of Eq. (19), no switch
    const double d = rx - position_;
    const double s2 = (sigma_ / d) * (sigma_ / d);
    const double s6 = s2 * s2 * s2;
    return 24.0 * epsilon_ / d * s6 * (2.0 * s6 - 1.0);
  }

  Kind kind_;
  double position_, sigma_, epsilon_, cutoff_;
  double contact_limit_;
  double energy_shift_;  // HARD: εσ exp(−d_c/σ); ADHESIVE: U(r_{x,c}) = −ε
};

}  // namespace lbmlsm::solid
