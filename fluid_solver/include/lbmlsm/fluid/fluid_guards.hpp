#pragma once
/// @file fluid_guards.hpp
/// Run-time guards of the fluid (docs/stability.md): a run that goes unstable stops at the step
/// where a guard sees it, with a message naming the quantity, the lattice node and the scene
/// parameter to change — never silent NaNs.
#include <cstdint>
#include <string>

#include "lbmlsm/fluid/fluid_lattice.hpp"
#include "lbmlsm/fluid/shell_coupling.hpp"

namespace lbmlsm::fluid {

/// What the last full check measured (for tests and reports).
struct FluidGuardReading {
  std::int64_t step = -1;
  double max_mach = 0.0;       ///< max |u|/c_f over the FLUID nodes
  Index max_mach_node = -1;
  double min_density = 0.0;    ///< min ρ over the FLUID nodes
  Index min_density_node = -1;
  double mass = 0.0;           ///< Σ ρ over the FLUID nodes (FluidLattice::total_mass order-free)
  double expected_mass = 0.0;  ///< the mass the CouplingStepReport balance predicts
  double mass_tolerance = 0.0; ///< the round-off bound |mass − expected_mass| is held to
};

/// The fluid guards. Checked, in this order, over every FLUID node:
///  - non-finite ρ or j (NaN/Inf): stop;
///  - ρ ≤ 0: stop (a negative density is no fluid; the LBM has left its compressible range);
///  - Mach number |u|/c_f: warn once past limits::kMachWarn, stop past limits::kMachStop;
///  - mass: M must equal M_ref + Σ(created − destroyed + bounce-back) mass of the steps since the
///    last check (the exact balance of CouplingStepReport) to a round-off bound.
///
/// Cost: one read of every fluid node's 19 distributions (FluidLattice::fluid_moments(), about half
/// the memory traffic of a lattice step), so the pass runs only every `check_every` steps; on
/// the steps whose observables are wanted the process reads the moments once for both, fused
/// into the lattice step (FluidLattice::step_with_moments(), the same bits). The mass
/// balance is accumulated every step (O(1)). The default interval keeps the guards below 1 % of
/// the fluid's time (docs/stability.md gives the measurement). Reductions use fixed node blocks
/// (FluidMoments): bit-identical for any thread count.
class FluidGuards {
 public:
  /// Full passes at least this often (coupling steps).
  static constexpr int kDefaultCheckEvery = 50;
  /// After the Mach warning the run is marginal: full passes this often (at most), so that a
  /// run heading for the stop limit is stopped close to where it crosses it.
  static constexpr int kCheckEveryAfterWarning = 5;

  /// `lattice` must outlive the guards. Call reset() once the initial state is set.
  explicit FluidGuards(const FluidLattice& lattice, int check_every = kDefaultCheckEvery);

  /// Takes the current state as the reference of the mass balance (after the initial state or
  /// a restart) and checks it (step = the current step, e.g. 0).
  /// @throws lbmlsm::Error as after_step().
  void reset(std::int64_t step);

  /// After the lattice step of coupling step `step`, with the report of its prepare_step().
  /// Runs the full check when check_due(step, full). `moments`, if given, must be
  /// lattice.fluid_moments() of the current state (read once and shared with the observables); else
  /// the check reads them itself.
  /// Returns a one-time warning (Mach past the warning limit), else "".
  /// @throws lbmlsm::Error naming the quantity, the node and its position, the step and the
  ///         scene parameter to change when a guard fails.
  std::string after_step(std::int64_t step, const CouplingStepReport& report, bool full,
                         const FluidMoments* moments = nullptr);
  /// Whether after_step(step, ·, full) runs the full check: `full` is true or step is a
  /// multiple of check_every (of kCheckEveryAfterWarning once warned).
  bool check_due(std::int64_t step, bool full) const;

  /// When a fluid step failed with `error` (e.g. a created node with a negative density): the
  /// guards' reading of the state at that step (non-finite, negative density, Mach; no mass
  /// balance mid-step) followed by the error, or the error alone when no guard fails.
  std::string diagnose(std::int64_t step, const std::string& error);

  const FluidGuardReading& last_reading() const { return reading_; }
  int check_every() const { return check_every_; }

  /// What the guards accumulate from step to step (the mass balance since the last pass, the
  /// warning state). Implicit coupling saves it at a step's start and restores it before the
  /// step is computed again, so a repeated step enters the balance once.
  struct State {
    double reference_mass = 0.0, balance = 0.0;
    int steps_since_check = 0;
    bool warned = false;
    FluidGuardReading reading;
  };
  State state() const { return {reference_mass_, balance_, steps_since_check_, warned_, reading_}; }
  void restore(const State& s) {
    reference_mass_ = s.reference_mass, balance_ = s.balance, steps_since_check_ = s.steps_since_check;
    warned_ = s.warned, reading_ = s.reading;
  }

 private:
  /// The full check (of `moments`, or of lattice_.fluid_moments() when null); throws on failure;
  /// returns a warning or "".
  std::string check(std::int64_t step, bool mass_balance = true,
                    const FluidMoments* moments = nullptr);
  std::string where(Index node) const;

  const FluidLattice& lattice_;
  int check_every_;
  double reference_mass_ = 0.0;  ///< M at the last full check
  double balance_ = 0.0;         ///< Σ expected mass change since then
  int steps_since_check_ = 0;
  bool warned_ = false;
  FluidGuardReading reading_;
};

}  // namespace lbmlsm::fluid
