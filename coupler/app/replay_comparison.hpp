#pragma once
/// @file replay_comparison.hpp
/// The verdict of a replay: compares what a replayed participant sent with what the recorded
/// one sent, value by value, and describes the first difference in the terms a user debugs with
/// (step, message field, the solid's node id, component, both values, their difference).
///
/// tolerance 0 means bit for bit: two doubles match only if their 64 bits are equal (so
/// -0.0 ≠ +0.0, and a NaN matches only the same NaN), because a deterministic solver fed the
/// same inputs reproduces its outputs exactly. tolerance X > 0 accepts
/// |replayed − recorded| ≤ X · scale, where scale is the largest |recorded| value of the same
/// array at that step (forces and positions have components that are zero up to round-off, so a
/// per-value relative test would be meaningless there) and |recorded| for a scalar observable.
#include <cstdint>
#include <string>
#include <vector>

namespace lbmlsm::coupler {

class ReplayComparison {
 public:
  ReplayComparison(double tolerance, std::vector<std::int64_t> node_ids);

  /// Compares two node-major [x0, y0, z0, x1, ...] arrays named `what` (e.g. "FluidForces.forces")
  /// of step `step`. Returns false, and records the first difference, if they differ.
  bool compare_array(std::int64_t step, const std::string& what, const std::vector<double>& recorded,
                     const double* replayed, std::size_t replayed_size);

  /// Compares named scalars (observables) of `what` (e.g. "FluidForces.observables").
  bool compare_scalars(std::int64_t step, const std::string& what, const std::vector<std::string>& names,
                       const std::vector<double>& recorded, const std::vector<double>& replayed);

  /// Compares two integer lists (node ids) that must be equal whatever the tolerance.
  bool compare_ids(const std::string& what, const std::vector<std::int64_t>& recorded,
                   const std::vector<std::int64_t>& replayed);

  bool matched() const { return mismatch_.empty(); }
  /// The first difference, as lines of text (empty when everything matched).
  const std::string& mismatch() const { return mismatch_; }
  double tolerance() const { return tolerance_; }
  double max_abs_difference() const { return max_abs_; }
  double max_relative_difference() const { return max_relative_; }
  std::int64_t values_compared() const { return compared_; }

 private:
  bool same(double recorded, double replayed, double scale) const;

  double tolerance_;
  std::vector<std::int64_t> node_ids_;
  std::string mismatch_;
  double max_abs_ = 0, max_relative_ = 0;
  std::int64_t compared_ = 0;
};

}  // namespace lbmlsm::coupler
