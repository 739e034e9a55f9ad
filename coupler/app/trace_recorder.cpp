#include "trace_recorder.hpp"

#include <sched.h>

#include <algorithm>
#include <cstdlib>
#include <limits>

#include "lbmlsm/common/check.hpp"
#include "trace_format.hpp"

namespace lbmlsm::coupler {

namespace {

/// Interface nodes per HDF5 chunk: 16384 × 3 doubles = 384 KiB, so that reading one node's
/// series (plot_trace.py) touches 384 KiB per step instead of the whole array.
constexpr std::size_t kChunkNodes = 16384;
/// Compression jobs allowed in flight before the coupler waits (3 arrays per step: two steps).
constexpr std::size_t kMaxPendingJobs = 6;

const char* kTimingNames[4] = {"compute_seconds", "exchange_seconds", "wait_seconds",
                               "coupler_wait_seconds"};
const char* kTimingDescriptions[4] = {
    "the participant's compute time for this step (StepTiming.compute_seconds)",
    "the participant's (de)serialisation and send time (StepTiming.exchange_seconds)",
    "the participant's time blocked waiting for this step's request (StepTiming.wait_seconds)",
    "the coupler's time blocked waiting for this participant's reply"};

long long parse_step(const std::string& text, const std::string& whole) {
  try {
    std::size_t used = 0;
    const long long value = std::stoll(text, &used);
    if (used == text.size()) return value;
  } catch (const std::exception&) {
  }
  LBMLSM_CHECK(false, "coupler: --record-steps " << whole << ": '" << text
                                                 << "' is not a step number (expected A:B, A: or :B)");
  return 0;
}

/// The thread count an OpenMP solver started from the same environment uses: OMP_NUM_THREADS
/// (its first entry) or, unset, the CPUs this process may run on (libgomp's default).
long long effective_omp_threads() {
  if (const char* env = std::getenv("OMP_NUM_THREADS"); env != nullptr && *env != '\0') {
    const long long n = std::atoll(env);
    if (n > 0) return n;
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) return CPU_COUNT(&set);
  return 0;
}

hid_t create_group(hid_t file, const char* name) {
  hid_t group = H5Gcreate2(file, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  LBMLSM_CHECK(group >= 0, "cannot create group /" << name << " in the trace");
  return group;
}

std::string join(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ",") + n;
  return out;
}

void write_matrix(hid_t parent, const char* name, const std::vector<double>& values, hsize_t rows,
                  hsize_t width, const char* unit, const char* description) {
  hsize_t dims[2] = {rows, width};
  hid_t space = H5Screate_simple(width == 1 ? 1 : 2, dims, nullptr);
  hid_t dataset = H5Dcreate2(parent, name, H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  LBMLSM_CHECK(dataset >= 0, "cannot create dataset " << name << " in the trace");
  if (rows > 0) H5Dwrite(dataset, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
  trace::write_string_attribute(dataset, "unit", unit);
  trace::write_string_attribute(dataset, "description", description);
  H5Dclose(dataset);
  H5Sclose(space);
}

}  // namespace

void add_trace_options(CommandLine& cli) {
  cli.add_option("record", "FILE", "record every exchanged message to this HDF5 trace (docs/output.md)", "");
  cli.add_option("record-every", "N", "record every N-th step (a trace with gaps cannot be replayed)", "1");
  cli.add_option("record-steps", "A:B", "record only steps A..B (A: or :B leave one end open)", "");
  cli.add_option("record-compression", "LEVEL", "deflate level of the trace arrays, 0 = none", "1");
}

TraceOptions trace_options_from(const CommandLine& cli) {
  TraceOptions options;
  options.path = cli.get("record");
  options.every = cli.get_int("record-every");
  LBMLSM_CHECK(options.every >= 1, "coupler: --record-every must be at least 1, got " << options.every);
  options.compression = static_cast<int>(cli.get_int("record-compression"));
  LBMLSM_CHECK(options.compression >= 0 && options.compression <= 9,
               "coupler: --record-compression must be in 0..9, got " << options.compression);
  const std::string range = cli.get("record-steps");
  if (!range.empty()) {
    const auto colon = range.find(':');
    LBMLSM_CHECK(colon != std::string::npos,
                 "coupler: --record-steps " << range << ": expected A:B, A: or :B");
    const std::string a = range.substr(0, colon), b = range.substr(colon + 1);
    if (!a.empty()) options.first = parse_step(a, range);
    if (!b.empty()) options.last = parse_step(b, range);
    LBMLSM_CHECK(options.first >= 1, "coupler: --record-steps " << range << ": steps start at 1");
    LBMLSM_CHECK(options.last == 0 || options.last >= options.first,
                 "coupler: --record-steps " << range << ": the last step is before the first");
  }
  const bool recording = !options.path.empty();
  LBMLSM_CHECK(recording || (options.every == 1 && range.empty()),
               "coupler: --record-every and --record-steps need --record FILE");
  return options;
}

TraceRecorder::TraceRecorder(TraceOptions options, const std::string& scene_text,
                             std::int64_t steps_requested, bool fluid_present)
    : options_(std::move(options)), fluid_present_(fluid_present) {
  hid_t access = H5Pcreate(H5P_FILE_ACCESS);
  // No file lock (as TimeSeriesFile): the trace may be read while the run goes on.
  H5Pset_file_locking(access, false, true);
  file_ = H5Fcreate(options_.path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access);
  H5Pclose(access);
  LBMLSM_CHECK(file_ >= 0, "cannot create trace file '" << options_.path << "'");
  using namespace trace;
  write_string_attribute(file_, "format", kFormat);
  write_int_attribute(file_, "format_version", kFormatVersion);
  write_int_attribute(file_, "protocol_version", proto::PROTOCOL_VERSION_CURRENT);
  write_string_attribute(file_, "lbmlsm_version", LBMLSM_VERSION);
  write_string_attribute(file_, "scene", scene_text);
  write_string_attribute(file_, "units", "lattice units: dx = dt = 1; times in seconds of wall clock");
  write_int_attribute(file_, "steps_requested", steps_requested);
  write_int_attribute(file_, "record_every", options_.every);
  write_int_attribute(file_, "record_first", options_.first);
  write_int_attribute(file_, "record_last", options_.last);
  write_int_attribute(file_, "compression", options_.compression);
  write_int_attribute(file_, "fluid_present", fluid_present_ ? 1 : 0);
  const char* env = std::getenv("OMP_NUM_THREADS");
  write_string_attribute(file_, "omp_num_threads_env", env ? env : "");
  write_int_attribute(file_, "omp_num_threads", effective_omp_threads());
  write_string_attribute(file_, "status", "running");
  write_string_attribute(file_, "error", "");
  for (const char* group : {kSteps, kSolidState, kFluidForcesGroup, kInterface, kSetup, kReady})
    H5Gclose(create_group(file_, group));

  step_ = add_column(kStep, 1, true, "1", "coupling step n");
  want_ = add_column(kWantObservables, 1, true, "1", "1 = observables were requested this step");
  for (int k = 0; k < 4; ++k) {
    solid_timing_[k] = add_column(("steps/solid_" + std::string(kTimingNames[k])).c_str(), 1, false,
                                  "s", kTimingDescriptions[k]);
  }
  if (fluid_present_) {
    for (int k = 0; k < 4; ++k) {
      fluid_timing_[k] = add_column(("steps/fluid_" + std::string(kTimingNames[k])).c_str(), 1,
                                    false, "s", kTimingDescriptions[k]);
    }
  }
  record_seconds_ = add_column("steps/record_seconds", 1, false, "s",
                               "the coupler's time spent recording this step (copying, waiting for "
                               "the compressor, writing, flushing)");
  const auto solid_names = observable_columns(*proto::SolidObservables::descriptor());
  solid_observables_ = add_column(kSolidObservables, static_cast<int>(solid_names.size()), false,
                                  "lattice units", "SolidState.observables (NaN unless requested)");
  write_string_attribute(columns_.back().dataset, "columns", join(solid_names));
  if (fluid_present_) {
    const auto fluid_names = observable_columns(*proto::FluidObservables::descriptor());
    fluid_observables_ = add_column(kFluidObservables, static_cast<int>(fluid_names.size()), false,
                                    "lattice units", "FluidForces.observables (NaN unless requested)");
    write_string_attribute(columns_.back().dataset, "columns", join(fluid_names));
  }
  compressor_ = std::make_unique<ChunkCompressor>(options_.compression);
  H5Fflush(file_, H5F_SCOPE_GLOBAL);
}

TraceRecorder::~TraceRecorder() {
  try {
    close("failed", "the coupler ended without closing the trace");
  } catch (...) {
  }
}

int TraceRecorder::add_column(const char* path, int width, bool integer, const char* unit,
                              const char* description) {
  const int rank = width == 1 ? 1 : 2;
  hsize_t dims[2] = {0, static_cast<hsize_t>(width)};
  hsize_t max_dims[2] = {H5S_UNLIMITED, static_cast<hsize_t>(width)};
  hsize_t chunk[2] = {1024, static_cast<hsize_t>(width)};
  hid_t space = H5Screate_simple(rank, dims, max_dims);
  hid_t properties = H5Pcreate(H5P_DATASET_CREATE);
  H5Pset_chunk(properties, rank, chunk);
  H5Pset_shuffle(properties);
  H5Pset_deflate(properties, 1);
  Column c;
  c.dataset = H5Dcreate2(file_, path, integer ? H5T_STD_I64LE : H5T_IEEE_F64LE, space, H5P_DEFAULT,
                         properties, H5P_DEFAULT);
  H5Pclose(properties);
  H5Sclose(space);
  LBMLSM_CHECK(c.dataset >= 0, "cannot create dataset " << path << " in the trace");
  trace::write_string_attribute(c.dataset, "unit", unit);
  trace::write_string_attribute(c.dataset, "description", description);
  c.width = width;
  c.integer = integer;
  columns_.push_back(std::move(c));
  return static_cast<int>(columns_.size()) - 1;
}

hid_t TraceRecorder::create_array_dataset(const char* path, const char* unit, const char* description) {
  const auto n = static_cast<hsize_t>(interface_nodes_);
  hsize_t dims[3] = {0, n, 3};
  hsize_t max_dims[3] = {H5S_UNLIMITED, n, 3};
  hsize_t chunk[3] = {1, static_cast<hsize_t>(chunk_nodes_), 3};
  hid_t space = H5Screate_simple(3, dims, max_dims);
  hid_t properties = H5Pcreate(H5P_DATASET_CREATE);
  H5Pset_chunk(properties, 3, chunk);
  // Chunks arrive pre-filtered (ChunkCompressor); the pipeline declared here is the one readers
  // undo, in this order.
  if (options_.compression > 0) {
    H5Pset_shuffle(properties);
    H5Pset_deflate(properties, static_cast<unsigned>(options_.compression));
  }
  hid_t dataset = H5Dcreate2(file_, path, H5T_IEEE_F64LE, space, H5P_DEFAULT, properties, H5P_DEFAULT);
  H5Pclose(properties);
  H5Sclose(space);
  LBMLSM_CHECK(dataset >= 0, "cannot create dataset " << path << " in the trace");
  trace::write_string_attribute(dataset, "unit", unit);
  trace::write_string_attribute(dataset, "description", description);
  return dataset;
}

void TraceRecorder::record_setup(proto::Role role, const std::string& implementation,
                                 const proto::Setup& setup, const proto::Ready& ready) {
  Stopwatch clock;
  const bool solid = role == proto::ROLE_SOLID;
  const std::string key = trace::role_key(solid);
  hid_t group = H5Gopen2(file_, trace::kSetup, H5P_DEFAULT);
  trace::write_bytes_dataset(group, key, setup.SerializeAsString(), "lbmlsm.proto.Setup");
  H5Gclose(group);
  group = H5Gopen2(file_, trace::kReady, H5P_DEFAULT);
  trace::write_bytes_dataset(group, key, ready.SerializeAsString(), "lbmlsm.proto.Ready");
  H5Gclose(group);
  trace::write_string_attribute(file_, key + "_implementation", implementation);
  if (solid) {
    // The interface node set is the solid's and fixed for the run: stored once.
    const proto::InterfaceNodes& interface = ready.interface();
    interface_nodes_ = interface.node_ids_size();
    hid_t g = H5Gopen2(file_, trace::kInterface, H5P_DEFAULT);
    const hsize_t n = static_cast<hsize_t>(interface_nodes_);
    hid_t space = H5Screate_simple(1, &n, nullptr);
    hid_t ids = H5Dcreate2(g, "node_ids", H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    LBMLSM_CHECK(ids >= 0, "cannot create /interface/node_ids in the trace");
    if (n > 0) H5Dwrite(ids, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, interface.node_ids().data());
    trace::write_string_attribute(ids, "description",
                                  "the solid's node numbers; row k of every [m, n, 3] array is node node_ids[k]");
    H5Dclose(ids);
    H5Sclose(space);
    const auto vec = [](const google::protobuf::RepeatedField<double>& r) {
      return std::vector<double>(r.begin(), r.end());
    };
    if (interface.reference_positions_size() == 3 * interface_nodes_)
      write_matrix(g, "reference_positions", vec(interface.reference_positions()), n, 3, "dx",
                   "undeformed positions X_i");
    if (interface.initial_positions_size() == 3 * interface_nodes_)
      write_matrix(g, "initial_positions", vec(interface.initial_positions()), n, 3, "dx",
                   "positions at t = 0");
    if (interface.initial_velocities_size() == 3 * interface_nodes_)
      write_matrix(g, "initial_velocities", vec(interface.initial_velocities()), n, 3, "dx/dt",
                   "velocities at t = 0");
    trace::write_double_attribute(g, "node_mass", interface.node_mass());
    H5Gclose(g);
    if (interface_nodes_ > 0) {
      chunk_nodes_ = std::min<std::size_t>(kChunkNodes, static_cast<std::size_t>(interface_nodes_));
      arrays_[kPositionsTag] = create_array_dataset(
          trace::kPositions, "dx", "SolidState.positions of the interface nodes (= FluidStep.positions)");
      arrays_[kVelocitiesTag] = create_array_dataset(
          trace::kVelocities, "dx/dt", "SolidState.velocities (= FluidStep.velocities)");
      if (fluid_present_) {
        arrays_[kForcesTag] = create_array_dataset(
            trace::kForces, "rho dx^4/dt^2",
            "FluidForces.forces, Eq. (16) (= the next step's SolidStep.fluid_forces)");
      }
    }
  }
  H5Fflush(file_, H5F_SCOPE_GLOBAL);
  pending_record_seconds_ += clock.seconds();
}

ChunkCompressor::Job TraceRecorder::copy_array(ArrayTag tag, const ArrayFrame& values) const {
  ChunkCompressor::Job job;
  job.tag = tag;
  job.row = rows_written_ + rows_buffered_;
  job.values.assign(values.begin(), values.end());
  job.chunk_values = 3 * chunk_nodes_;
  return job;
}

void TraceRecorder::record_solid(std::int64_t step, const proto::SolidStep& request,
                                 const proto::SolidState& reply, const ArrayFrame& positions,
                                 const ArrayFrame& velocities, double coupler_wait_total) {
  Stopwatch clock;
  const double coupler_wait = coupler_wait_total - solid_wait_before_;
  solid_wait_before_ = coupler_wait_total;
  pending_ = false;
  if (closed_ || !options_.selected(step)) return;
  // Wrong sizes are the coupler's protocol error to report (it checks after this hook).
  const auto n3 = static_cast<std::size_t>(3 * interface_nodes_);
  if (positions.size() != n3 || velocities.size() != n3) return;
  pending_ = true;
  pending_step_ = step;
  pending_want_ = request.want_observables();
  const auto& t = reply.timing();
  pending_solid_timing_[0] = t.compute_seconds();
  pending_solid_timing_[1] = t.exchange_seconds();
  pending_solid_timing_[2] = t.wait_seconds();
  pending_solid_timing_[3] = coupler_wait;
  pending_solid_observables_ = trace::flatten_observables(reply.observables());
  pending_arrays_.clear();
  if (interface_nodes_ > 0) {
    pending_arrays_.push_back(copy_array(kPositionsTag, positions));
    pending_arrays_.push_back(copy_array(kVelocitiesTag, velocities));
  }
  pending_record_seconds_ += clock.seconds();
  if (!fluid_present_) commit_step();
}

void TraceRecorder::record_fluid(std::int64_t step, const proto::FluidStep& request,
                                 const proto::FluidForces& reply, const ArrayFrame& forces,
                                 double coupler_wait_total) {
  Stopwatch clock;
  const double coupler_wait = coupler_wait_total - fluid_wait_before_;
  fluid_wait_before_ = coupler_wait_total;
  if (closed_ || !pending_ || pending_step_ != step) return;
  LBMLSM_ASSERT(request.step() == step);
  (void)request;  // its arrays are the solid's of this step, already held
  LBMLSM_CHECK(forces.size() == static_cast<std::size_t>(3 * interface_nodes_),
               "trace: the fluid sent " << forces.size() << " force values for " << interface_nodes_
                                        << " interface nodes at step " << step);
  const auto& t = reply.timing();
  push(fluid_timing_[0], t.compute_seconds());
  push(fluid_timing_[1], t.exchange_seconds());
  push(fluid_timing_[2], t.wait_seconds());
  push(fluid_timing_[3], coupler_wait);
  for (double v : trace::flatten_observables(reply.observables())) push(fluid_observables_, v);
  if (!reply.has_observables() || !pending_want_) {
    // Not requested: store NaN rather than proto defaults that look like data.
    auto& buffer = columns_[static_cast<std::size_t>(fluid_observables_)].buffer;
    std::fill(buffer.end() - columns_[static_cast<std::size_t>(fluid_observables_)].width, buffer.end(),
              std::numeric_limits<double>::quiet_NaN());
  }
  if (interface_nodes_ > 0) pending_arrays_.push_back(copy_array(kForcesTag, forces));
  pending_record_seconds_ += clock.seconds();
  commit_step();
}

void TraceRecorder::commit_step() {
  Stopwatch clock;
  pending_ = false;
  push(step_, static_cast<double>(pending_step_));
  push(want_, pending_want_ ? 1.0 : 0.0);
  for (int k = 0; k < 4; ++k) push(solid_timing_[k], pending_solid_timing_[k]);
  const std::size_t width = pending_solid_observables_.size();
  for (double v : pending_solid_observables_)
    push(solid_observables_, pending_want_ ? v : std::numeric_limits<double>::quiet_NaN());
  LBMLSM_ASSERT(static_cast<int>(width) == columns_[static_cast<std::size_t>(solid_observables_)].width);
  (void)width;
  for (auto& job : pending_arrays_) compressor_->submit(std::move(job), kMaxPendingJobs);
  pending_arrays_.clear();
  write_finished(false);
  push(record_seconds_, pending_record_seconds_ + clock.seconds());
  pending_record_seconds_ = 0;
  ++rows_buffered_;
  if (since_flush_.seconds() >= options_.flush_seconds) {
    Stopwatch flushing;
    flush();
    pending_record_seconds_ += flushing.seconds();  // counted in the next step
  }
}

void TraceRecorder::write_finished(bool wait_all) {
  for (ChunkCompressor::Job& job : compressor_->take_finished(wait_all)) {
    LBMLSM_CHECK(job.error.empty(), job.error);
    hid_t dataset = arrays_[job.tag];
    LBMLSM_ASSERT(dataset >= 0);
    hsize_t dims[3] = {0, 0, 0};
    hid_t space = H5Dget_space(dataset);
    H5Sget_simple_extent_dims(space, dims, nullptr);
    H5Sclose(space);
    if (dims[0] < static_cast<hsize_t>(job.row) + 1) {
      dims[0] = static_cast<hsize_t>(job.row) + 1;
      H5Dset_extent(dataset, dims);
    }
    for (std::size_t c = 0; c < job.chunks.size(); ++c) {
      const hsize_t offset[3] = {static_cast<hsize_t>(job.row), c * chunk_nodes_, 0};
      const herr_t status = H5Dwrite_chunk(dataset, H5P_DEFAULT, 0, offset, job.chunks[c].size(),
                                           job.chunks[c].data());
      LBMLSM_CHECK(status >= 0, "cannot write a chunk of step row " << job.row << " to the trace");
    }
  }
}

void TraceRecorder::flush() {
  if (file_ < 0) return;
  write_finished(true);
  const std::int64_t complete = rows_buffered_;
  if (complete > 0) {
    for (Column& c : columns_) {
      const int rank = c.width == 1 ? 1 : 2;
      hsize_t dims[2] = {static_cast<hsize_t>(rows_written_ + complete), static_cast<hsize_t>(c.width)};
      H5Dset_extent(c.dataset, dims);
      hid_t file_space = H5Dget_space(c.dataset);
      hsize_t start[2] = {static_cast<hsize_t>(rows_written_), 0};
      hsize_t count[2] = {static_cast<hsize_t>(complete), static_cast<hsize_t>(c.width)};
      H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, count, nullptr);
      hid_t memory_space = H5Screate_simple(rank, count, nullptr);
      const std::size_t values = static_cast<std::size_t>(complete) * static_cast<std::size_t>(c.width);
      herr_t status;
      if (c.integer) {
        std::vector<std::int64_t> v(values);
        for (std::size_t i = 0; i < values; ++i) v[i] = static_cast<std::int64_t>(c.buffer[i]);
        status = H5Dwrite(c.dataset, H5T_NATIVE_INT64, memory_space, file_space, H5P_DEFAULT, v.data());
      } else {
        status = H5Dwrite(c.dataset, H5T_NATIVE_DOUBLE, memory_space, file_space, H5P_DEFAULT,
                          c.buffer.data());
      }
      H5Sclose(memory_space);
      H5Sclose(file_space);
      LBMLSM_CHECK(status >= 0, "cannot write a per-step dataset of the trace");
      c.buffer.erase(c.buffer.begin(), c.buffer.begin() + static_cast<std::ptrdiff_t>(values));
    }
    rows_written_ += complete;
    rows_buffered_ -= complete;
  }
  trace::write_double_attribute(file_, "compress_seconds", compressor_->busy_seconds());
  H5Fflush(file_, H5F_SCOPE_GLOBAL);
  since_flush_.restart();
}

void TraceRecorder::close(const std::string& status, const std::string& error) {
  if (closed_ || file_ < 0) return;
  closed_ = true;
  pending_ = false;  // a step whose fluid reply never came is not recorded
  pending_arrays_.clear();
  flush();
  trace::write_string_attribute(file_, "status", status);
  trace::write_string_attribute(file_, "error", error);
  trace::write_int_attribute(file_, "recorded_steps", rows_written_);
  for (hid_t& a : arrays_)
    if (a >= 0) H5Dclose(a), a = -1;
  for (Column& c : columns_)
    if (c.dataset >= 0) H5Dclose(c.dataset), c.dataset = -1;
  H5Fclose(file_);
  file_ = -1;
  compressor_.reset();
}

}  // namespace lbmlsm::coupler
