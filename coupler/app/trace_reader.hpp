#pragma once
/// @file trace_reader.hpp
/// Read access to a coupling trace written by TraceRecorder (layout: trace_format.hpp,
/// docs/output.md): the recorded Setup/Ready messages, the per-step arrays and observables.
/// The number of recorded steps is the length of /steps/step (array datasets may hold one more
/// row when the coupler itself died between two flushes).
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

#include "lbmlsm/proto/coupling.pb.h"

namespace lbmlsm::coupler {

class TraceReader {
 public:
  /// Opens `path` read-only (no file lock). Throws lbmlsm::Error if it is not a trace.
  explicit TraceReader(const std::string& path);
  ~TraceReader();
  TraceReader(const TraceReader&) = delete;
  TraceReader& operator=(const TraceReader&) = delete;

  const std::string& path() const { return path_; }
  /// Number of recorded steps m and their step numbers.
  std::int64_t rows() const { return static_cast<std::int64_t>(steps_.size()); }
  const std::vector<std::int64_t>& steps() const { return steps_; }
  const std::vector<std::int64_t>& want_observables() const { return want_observables_; }
  std::int64_t interface_nodes() const { return static_cast<std::int64_t>(node_ids_.size()); }
  const std::vector<std::int64_t>& node_ids() const { return node_ids_; }
  bool fluid_present() const { return fluid_present_; }

  std::string string_attribute(const std::string& name) const;
  long long int_attribute(const std::string& name) const;

  /// Whether the trace holds `role`'s Setup and Ready.
  bool has_setup(bool solid) const;
  proto::Setup setup(bool solid) const;
  proto::Ready ready(bool solid) const;

  /// Row `row` of an [m, n, 3] array (trace::kPositions, kVelocities, kForces): 3n values.
  void read_array(const char* dataset, std::int64_t row, std::vector<double>& out) const;
  /// Row `row` of an observables table (trace::kSolidObservables / kFluidObservables) and its
  /// column names.
  std::vector<double> read_observables(const char* dataset, std::int64_t row) const;
  std::vector<std::string> observable_columns(const char* dataset) const;

  /// Empty when the trace can be replayed from the initial state (steps 1..m without gaps);
  /// otherwise the reason it cannot.
  std::string replay_refusal(std::int64_t first_step = 1) const;

 private:
  std::vector<std::int64_t> read_int_column(const char* dataset) const;

  std::string path_;
  hid_t file_ = -1;
  std::vector<std::int64_t> steps_, want_observables_, node_ids_;
  bool fluid_present_ = false;
};

}  // namespace lbmlsm::coupler
