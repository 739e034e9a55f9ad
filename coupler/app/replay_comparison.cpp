#include "replay_comparison.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>

namespace lbmlsm::coupler {

namespace {

std::string exact(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}

std::string brief(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.3g", v);
  return buffer;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

}  // namespace

ReplayComparison::ReplayComparison(double tolerance, std::vector<std::int64_t> node_ids)
    : tolerance_(tolerance), node_ids_(std::move(node_ids)) {}

bool ReplayComparison::same(double recorded, double replayed, double scale) const {
  if (tolerance_ == 0) return same_bits(recorded, replayed);
  if (std::isnan(recorded) || std::isnan(replayed)) return std::isnan(recorded) && std::isnan(replayed);
  return std::fabs(replayed - recorded) <= tolerance_ * scale;
}

bool ReplayComparison::compare_array(std::int64_t step, const std::string& what,
                                     const std::vector<double>& recorded, const double* replayed,
                                     std::size_t replayed_size) {
  if (replayed_size != recorded.size()) {
    std::ostringstream s;
    s << "replay: MISMATCH at step " << step << " in " << what << ": the replayed participant sent "
      << replayed_size << " values, the recorded one " << recorded.size();
    mismatch_ = s.str();
    return false;
  }
  double scale = 0;
  for (double v : recorded)
    if (std::isfinite(v)) scale = std::max(scale, std::fabs(v));
  std::size_t first = recorded.size(), differing = 0;
  double step_max = 0;
  for (std::size_t i = 0; i < recorded.size(); ++i) {
    const double d = std::fabs(replayed[i] - recorded[i]);
    if (std::isfinite(d)) {
      max_abs_ = std::max(max_abs_, d);
      step_max = std::max(step_max, d);
      if (scale > 0) max_relative_ = std::max(max_relative_, d / scale);
    }
    if (!same(recorded[i], replayed[i], scale)) {
      if (first == recorded.size()) first = i;
      ++differing;
    }
  }
  compared_ += static_cast<std::int64_t>(recorded.size());
  if (differing == 0) return true;
  const std::size_t node = first / 3;
  const char component = "xyz"[first % 3];
  const double a = recorded[first], b = replayed[first];
  std::ostringstream s;
  s << "replay: MISMATCH at step " << step << " in " << what << ": node "
    << (node < node_ids_.size() ? node_ids_[node] : static_cast<std::int64_t>(node)) << " (interface index "
    << node << ") component " << component << ": recorded " << exact(a) << ", replayed " << exact(b)
    << ", difference " << brief(b - a);
  if (scale > 0) s << " (" << brief(std::fabs(b - a) / scale) << " of the array's largest |value| " << brief(scale) << ")";
  s << "\nreplay: " << differing << " of " << recorded.size() << " values of " << what
    << " differ at step " << step << ", max |diff| there " << brief(step_max);
  mismatch_ = s.str();
  return false;
}

bool ReplayComparison::compare_scalars(std::int64_t step, const std::string& what,
                                       const std::vector<std::string>& names,
                                       const std::vector<double>& recorded,
                                       const std::vector<double>& replayed) {
  const std::size_t n = std::min({names.size(), recorded.size(), replayed.size()});
  for (std::size_t i = 0; i < n; ++i) {
    const double a = recorded[i], b = replayed[i];
    const double d = std::fabs(b - a);
    if (std::isfinite(d)) {
      max_abs_ = std::max(max_abs_, d);
      if (a != 0) max_relative_ = std::max(max_relative_, d / std::fabs(a));
    }
    ++compared_;
    if (!same(a, b, std::fabs(a))) {
      std::ostringstream s;
      s << "replay: MISMATCH at step " << step << " in " << what << "." << names[i] << ": recorded "
        << exact(a) << ", replayed " << exact(b) << ", difference " << brief(b - a);
      mismatch_ = s.str();
      return false;
    }
  }
  return true;
}

bool ReplayComparison::compare_ids(const std::string& what, const std::vector<std::int64_t>& recorded,
                                   const std::vector<std::int64_t>& replayed) {
  if (recorded == replayed) return true;
  std::ostringstream s;
  s << "replay: MISMATCH in " << what << ": ";
  if (recorded.size() != replayed.size()) {
    s << "the replayed participant reports " << replayed.size() << " interface nodes, the recorded one "
      << recorded.size();
  } else {
    const auto k = static_cast<std::size_t>(
        std::mismatch(recorded.begin(), recorded.end(), replayed.begin()).first - recorded.begin());
    s << "interface index " << k << ": recorded node " << recorded[k] << ", replayed node " << replayed[k];
  }
  mismatch_ = s.str();
  return false;
}

}  // namespace lbmlsm::coupler
