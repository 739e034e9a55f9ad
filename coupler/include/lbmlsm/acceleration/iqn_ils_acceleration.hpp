#pragma once
/// @file iqn_ils_acceleration.hpp
/// Interface quasi-Newton with an inverse Jacobian from a least-squares model, IQN-ILS
/// (Degroote, Bathe & Vierendeels, Comput. Struct. 87, 793 (2009); preCICE's
/// IQNILSAcceleration; Anderson mixing). With r_k = H(F~_k) − F~_k, iteration k of a step keeps
/// the differences
///
///   V = [Δr_k, Δr_{k−1}, ...],   W = [ΔH_k, ΔH_{k−1}, ...],   Δr_k = r_k − r_{k−1},
///                                                             ΔH_k = H(F~_k) − H(F~_{k−1}),
///
/// newest first, plus those of the last `reuse` steps, solves min_α |V α + r_k|₂ (QR by
/// modified Gram–Schmidt), and sets
///
///   F~_{k+1} = H(F~_k) + W α.
///
/// Without columns (the first iteration of the first step, or of every step when reuse = 0)
/// it under-relaxes: F~_1 = F~_0 + ω_init r_0. On a linear map H(F) = A F + b in R^m with
/// independent columns the residual after iteration k is minimal over a Krylov space of
/// dimension k, so the fixed point is reached in at most m + 1 iterations
/// (tests/coupler/test_acceleration.cpp).
///
/// Filter: a column whose part orthogonal to the newer ones is below kFilterLimit of its own
/// norm is dependent on them to round-off (α would be huge and amplify the round-off) and is
/// dropped, as preCICE's QR filters do. The limit is a round-off guard only: looser limits
/// (1e-2 ... 1e-6 were tried) drop columns that still carry a new direction and break the
/// finite termination on linear maps (tests/coupler/test_acceleration.cpp). Columns beyond the
/// vector length cannot be independent and are dropped too (oldest first).
///
/// Memory: 2 × 3n doubles per column, at most max_iterations × (reuse + 1) columns: at paper
/// scale (n = 207 412) 10 MB per column.
#include <cstddef>
#include <deque>
#include <vector>

#include "lbmlsm/acceleration/interface_acceleration.hpp"

namespace lbmlsm::acceleration {

class IqnIlsAcceleration final : public InterfaceAcceleration {
 public:
  static constexpr double kFilterLimit = 1e-10;

  /// `initial_relaxation` ω_init in (0, 1]; `reuse` past steps whose columns are kept (≥ 0).
  IqnIlsAcceleration(double initial_relaxation, int reuse);

  void next_input(int iteration, const double* input, const double* output, double* next,
                  std::size_t n) override;
  void end_step(int iteration, const double* input, const double* output, std::size_t n) override;
  std::vector<double> saved_state() const override;
  void restore_state(const std::vector<double>& state) override;
  std::string name() const override { return "IQN_ILS"; }

  /// Columns used by the last next_input() (after filtering).
  std::size_t columns_used() const { return columns_used_; }

 private:
  struct Column {
    std::vector<double> v, w;  ///< Δr, ΔH
  };
  /// Adds the column of iteration k ≥ 1 (from k − 1) to current_ and keeps k's values.
  void add_column(int iteration, const double* input, const double* output, std::size_t n,
                  std::vector<double>& residual);
  double initial_relaxation_;
  int reuse_;
  std::deque<Column> current_;              ///< this step's columns, newest first
  std::deque<std::deque<Column>> past_;     ///< past steps' columns, newest step first
  std::vector<double> last_output_, last_residual_;  ///< H(F~_{k−1}), r_{k−1} of this step
  std::size_t columns_used_ = 0;
};

}  // namespace lbmlsm::acceleration
