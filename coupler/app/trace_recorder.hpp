#pragma once
/// @file trace_recorder.hpp
/// The coupling trace (`coupler --record trace.h5`, layout in docs/output.md and
/// trace_format.hpp): every message that crosses the coupler in the selected steps, decoded, so
/// that one participant can later be replayed alone against the recorded other side
/// (replay.hpp) and the exchanged data can be plotted.
///
/// The coupler calls the hooks below only when recording is on (a null pointer check when off).
/// Per-step arrays are copied and handed to a ChunkCompressor; compressed chunks are written
/// and the file flushed at least every `flush_seconds`, so a trace survives the death of any
/// process up to the last flush and can be read while the run goes on (no HDF5 file lock).
#include <hdf5.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "chunk_compressor.hpp"
#include "lbmlsm/common/command_line.hpp"
#include "lbmlsm/common/coupling_message.hpp"
#include "lbmlsm/common/stopwatch.hpp"
#include "lbmlsm/proto/coupling.pb.h"

namespace lbmlsm::coupler {

/// Which steps to record, and how.
struct TraceOptions {
  std::string path;             // empty: no recording
  std::int64_t every = 1;       // record steps first, first + every, ...
  std::int64_t first = 1;
  std::int64_t last = 0;        // 0: up to the last step
  int compression = 1;          // zlib level (1 = fastest); 0 = no compression
  double flush_seconds = 2.0;   // at most this much wall time between flushes

  bool selected(std::int64_t step) const {
    return step >= first && (last == 0 || step <= last) && (step - first) % every == 0;
  }
};

/// Declares --record, --record-every, --record-steps, --record-compression.
void add_trace_options(CommandLine& cli);
/// Reads them back; throws lbmlsm::Error on a malformed value (e.g. --record-steps 5:2).
TraceOptions trace_options_from(const CommandLine& cli);

class TraceRecorder {
 public:
  /// Creates (truncates) options.path. `scene_text` is the merged scene.
  TraceRecorder(TraceOptions options, const std::string& scene_text, std::int64_t steps_requested,
                bool fluid_present);
  ~TraceRecorder();
  TraceRecorder(const TraceRecorder&) = delete;
  TraceRecorder& operator=(const TraceRecorder&) = delete;

  /// The Setup the coupler sent to a participant and its Ready reply. The solid's Ready fixes
  /// the interface node set (node ids, stored once) and the shape of the per-step arrays.
  void record_setup(proto::Role role, const std::string& implementation, const proto::Setup& setup,
                    const proto::Ready& ready);

  /// Step `step`'s solid exchange: the request sent (its header) and the reply received with
  /// its array frames. `coupler_wait_total` is the coupler's running total of seconds blocked
  /// on the solid. Called for every step (before the frames are forwarded); only selected
  /// steps are stored (the arrays copied).
  void record_solid(std::int64_t step, const proto::SolidStep& request, const proto::SolidState& reply,
                    const ArrayFrame& positions, const ArrayFrame& velocities, double coupler_wait_total);
  /// The fluid half of the same step (not called without a fluid). A step is stored once both
  /// halves arrived: a step whose fluid reply never came is not in the trace.
  void record_fluid(std::int64_t step, const proto::FluidStep& request,
                    const proto::FluidForces& reply, const ArrayFrame& forces, double coupler_wait_total);

  /// Writes everything, records how the run ended (status "completed", "failed", ...) and
  /// closes the file. Called once at the end of the run; the destructor does it if not.
  void close(const std::string& status, const std::string& error);

  /// Steps stored so far (written or buffered).
  std::int64_t recorded_steps() const { return rows_written_ + rows_buffered_; }

 private:
  /// One per-step dataset under /steps (or an observables table), buffered until the next
  /// flush like TimeSeriesFile's columns.
  struct Column {
    hid_t dataset = -1;
    int width = 1;
    bool integer = false;
    std::vector<double> buffer;  // rows_buffered_ * width values
  };
  enum ArrayTag { kPositionsTag = 0, kVelocitiesTag = 1, kForcesTag = 2 };

  hid_t create_array_dataset(const char* path, const char* unit, const char* description);
  int add_column(const char* path, int width, bool integer, const char* unit, const char* description);
  void push(int column, double value) { columns_[static_cast<std::size_t>(column)].buffer.push_back(value); }
  ChunkCompressor::Job copy_array(ArrayTag tag, const ArrayFrame& values) const;
  void commit_step();
  void write_finished(bool wait_all);
  void flush();

  TraceOptions options_;
  bool fluid_present_;
  std::int64_t interface_nodes_ = 0;
  std::size_t chunk_nodes_ = 0;
  hid_t file_ = -1;
  hid_t arrays_[3] = {-1, -1, -1};  // positions, velocities, forces: [m, n, 3]
  std::vector<Column> columns_;
  int step_ = -1, want_ = -1, solid_timing_[4] = {-1, -1, -1, -1}, fluid_timing_[4] = {-1, -1, -1, -1},
      record_seconds_ = -1, solid_observables_ = -1, fluid_observables_ = -1;
  std::int64_t rows_written_ = 0, rows_buffered_ = 0;
  std::unique_ptr<ChunkCompressor> compressor_;

  // The step in progress (its solid half arrived, the fluid half not yet).
  bool pending_ = false;
  std::int64_t pending_step_ = 0;
  bool pending_want_ = false;
  double pending_solid_timing_[4] = {0, 0, 0, 0};
  std::vector<double> pending_solid_observables_;
  std::vector<ChunkCompressor::Job> pending_arrays_;
  double pending_record_seconds_ = 0;

  double solid_wait_before_ = 0, fluid_wait_before_ = 0;
  Stopwatch since_flush_;
  bool closed_ = false;
};

}  // namespace lbmlsm::coupler
