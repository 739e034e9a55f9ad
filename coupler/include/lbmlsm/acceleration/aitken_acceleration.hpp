#pragma once
/// @file aitken_acceleration.hpp
/// Aitken's dynamic under-relaxation (Irons & Tuck 1969; Küttler & Wall, Comput. Mech. 43, 61
/// (2008); preCICE's AitkenAcceleration). With r_k = H(F~_k) − F~_k:
///
///   F~_{k+1} = F~_k + ω_k r_k,
///   ω_0 = sign(ω_prev) min(ω_init, |ω_prev|)   (ω_prev: the last factor of the previous step;
///                                               ω_init before the first step),
///   ω_k = −ω_{k−1} (r_{k−1} · (r_k − r_{k−1})) / |r_k − r_{k−1}|²   (k ≥ 1).
///
/// For a scalar linear map H(F) = a F + b this is the secant method: ω_1 makes F~_2 the exact
/// fixed point (tests/coupler/test_acceleration.cpp); in general it minimises the residual
/// along the last step. State between steps: ω_prev only.
#include <vector>

#include "lbmlsm/acceleration/interface_acceleration.hpp"

namespace lbmlsm::acceleration {

class AitkenAcceleration final : public InterfaceAcceleration {
 public:
  /// `initial_relaxation` ω_init in (0, 1].
  explicit AitkenAcceleration(double initial_relaxation);

  void next_input(int iteration, const double* input, const double* output, double* next,
                  std::size_t n) override;
  void end_step(int, const double*, const double*, std::size_t) override {}
  std::vector<double> saved_state() const override { return {omega_}; }
  void restore_state(const std::vector<double>& state) override;
  std::string name() const override { return "AITKEN"; }

  /// The factor ω of the last next_input().
  double omega() const { return omega_; }

 private:
  double initial_relaxation_;
  double omega_;                  ///< ω of the last iteration (carried into the next step)
  std::vector<double> residual_;  ///< r_{k−1}
};

}  // namespace lbmlsm::acceleration
