#include "trace_reader.hpp"

#include <sstream>

#include "lbmlsm/common/check.hpp"
#include "trace_format.hpp"

namespace lbmlsm::coupler {

TraceReader::TraceReader(const std::string& path) : path_(path), file_(trace::open_read_only(path)) {
  LBMLSM_CHECK(trace::has_attribute(file_, "format") &&
                   trace::read_string_attribute(file_, "format") == trace::kFormat,
               "'" << path << "' is not an lbmlsm coupling trace (no format = \"" << trace::kFormat
                   << "\" attribute; traces are written by `lbmlsm run --record`)");
  const long long version = trace::read_int_attribute(file_, "format_version");
  LBMLSM_CHECK(version == trace::kFormatVersion, "trace '" << path << "' has format version " << version
                                                           << "; this build reads version "
                                                           << trace::kFormatVersion);
  fluid_present_ = trace::read_int_attribute(file_, "fluid_present") != 0;
  steps_ = read_int_column(trace::kStep);
  want_observables_ = read_int_column(trace::kWantObservables);
  // Both columns are flushed together; a shorter one would mean a torn write.
  if (want_observables_.size() < steps_.size()) steps_.resize(want_observables_.size());
  if (H5Lexists(file_, trace::kInterface, H5P_DEFAULT) > 0 &&
      H5Lexists(file_, trace::kNodeIds, H5P_DEFAULT) > 0)
    node_ids_ = read_int_column(trace::kNodeIds);
}

TraceReader::~TraceReader() {
  if (file_ >= 0) H5Fclose(file_);
}

std::vector<std::int64_t> TraceReader::read_int_column(const char* name) const {
  LBMLSM_CHECK(H5Lexists(file_, trace::kSteps, H5P_DEFAULT) > 0 && H5Lexists(file_, name, H5P_DEFAULT) > 0,
               "trace '" << path_ << "' has no dataset /" << name);
  hid_t dataset = H5Dopen2(file_, name, H5P_DEFAULT);
  hid_t space = H5Dget_space(dataset);
  const hssize_t n = H5Sget_simple_extent_npoints(space);
  std::vector<std::int64_t> values(static_cast<std::size_t>(n));
  herr_t status = n > 0 ? H5Dread(dataset, H5T_NATIVE_INT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data()) : 0;
  H5Sclose(space);
  H5Dclose(dataset);
  LBMLSM_CHECK(status >= 0, "cannot read /" << name << " of trace '" << path_ << "'");
  return values;
}

std::string TraceReader::string_attribute(const std::string& name) const {
  return trace::has_attribute(file_, name) ? trace::read_string_attribute(file_, name) : std::string();
}

long long TraceReader::int_attribute(const std::string& name) const {
  return trace::read_int_attribute(file_, name);
}

bool TraceReader::has_setup(bool solid) const {
  const std::string name = std::string(trace::kSetup) + "/" + trace::role_key(solid);
  const std::string ready = std::string(trace::kReady) + "/" + trace::role_key(solid);
  return H5Lexists(file_, trace::kSetup, H5P_DEFAULT) > 0 && H5Lexists(file_, name.c_str(), H5P_DEFAULT) > 0 &&
         H5Lexists(file_, ready.c_str(), H5P_DEFAULT) > 0;
}

proto::Setup TraceReader::setup(bool solid) const {
  proto::Setup setup;
  LBMLSM_CHECK(setup.ParseFromString(trace::read_bytes_dataset(
                   file_, std::string(trace::kSetup) + "/" + trace::role_key(solid))),
               "trace '" << path_ << "': /setup/" << trace::role_key(solid) << " is not a Setup message");
  return setup;
}

proto::Ready TraceReader::ready(bool solid) const {
  proto::Ready ready;
  LBMLSM_CHECK(ready.ParseFromString(trace::read_bytes_dataset(
                   file_, std::string(trace::kReady) + "/" + trace::role_key(solid))),
               "trace '" << path_ << "': /ready/" << trace::role_key(solid) << " is not a Ready message");
  return ready;
}

void TraceReader::read_array(const char* name, std::int64_t row, std::vector<double>& out) const {
  LBMLSM_ASSERT(row >= 0 && row < rows());
  LBMLSM_CHECK(H5Lexists(file_, name, H5P_DEFAULT) > 0, "trace '" << path_ << "' has no dataset /" << name);
  hid_t dataset = H5Dopen2(file_, name, H5P_DEFAULT);
  hid_t space = H5Dget_space(dataset);
  hsize_t dims[3] = {0, 0, 0};
  LBMLSM_CHECK(H5Sget_simple_extent_ndims(space) == 3, "trace /" << name << " is not an [m, n, 3] array");
  H5Sget_simple_extent_dims(space, dims, nullptr);
  LBMLSM_CHECK(static_cast<std::int64_t>(dims[0]) > row && dims[2] == 3,
               "trace /" << name << " has " << dims[0] << " rows; row " << row << " is missing");
  const hsize_t start[3] = {static_cast<hsize_t>(row), 0, 0};
  const hsize_t count[3] = {1, dims[1], 3};
  H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr);
  const hsize_t values = 3 * dims[1];
  hid_t memory = H5Screate_simple(1, &values, nullptr);
  out.resize(values);
  const herr_t status = H5Dread(dataset, H5T_NATIVE_DOUBLE, memory, space, H5P_DEFAULT, out.data());
  H5Sclose(memory);
  H5Sclose(space);
  H5Dclose(dataset);
  LBMLSM_CHECK(status >= 0, "cannot read row " << row << " of /" << name << " in '" << path_ << "'");
}

std::vector<double> TraceReader::read_observables(const char* name, std::int64_t row) const {
  LBMLSM_CHECK(H5Lexists(file_, name, H5P_DEFAULT) > 0, "trace '" << path_ << "' has no dataset /" << name);
  hid_t dataset = H5Dopen2(file_, name, H5P_DEFAULT);
  hid_t space = H5Dget_space(dataset);
  hsize_t dims[2] = {0, 1};
  const int rank = H5Sget_simple_extent_ndims(space);
  H5Sget_simple_extent_dims(space, dims, nullptr);
  if (rank == 1) dims[1] = 1;
  LBMLSM_CHECK(static_cast<std::int64_t>(dims[0]) > row, "trace /" << name << ": row " << row << " is missing");
  const hsize_t start[2] = {static_cast<hsize_t>(row), 0};
  const hsize_t count[2] = {1, dims[1]};
  H5Sselect_hyperslab(space, H5S_SELECT_SET, start, nullptr, count, nullptr);
  hid_t memory = H5Screate_simple(1, &count[1], nullptr);
  std::vector<double> out(dims[1]);
  const herr_t status = H5Dread(dataset, H5T_NATIVE_DOUBLE, memory, space, H5P_DEFAULT, out.data());
  H5Sclose(memory);
  H5Sclose(space);
  H5Dclose(dataset);
  LBMLSM_CHECK(status >= 0, "cannot read row " << row << " of /" << name);
  return out;
}

std::vector<std::string> TraceReader::observable_columns(const char* name) const {
  hid_t dataset = H5Dopen2(file_, name, H5P_DEFAULT);
  LBMLSM_CHECK(dataset >= 0, "trace '" << path_ << "' has no dataset /" << name);
  const std::string joined = trace::read_string_attribute(dataset, "columns");
  H5Dclose(dataset);
  std::vector<std::string> names;
  std::stringstream stream(joined);
  for (std::string item; std::getline(stream, item, ',');) names.push_back(item);
  return names;
}

std::string TraceReader::replay_refusal(std::int64_t first_step) const {
  std::ostringstream why;
  if (steps_.empty()) {
    why << "trace '" << path_ << "' holds no recorded step";
    return why.str();
  }
  const std::int64_t first = steps_.front();
  std::int64_t gap_after = -1;
  for (std::size_t k = 0; k < steps_.size(); ++k) {
    if (steps_[k] != first + static_cast<std::int64_t>(k)) {
      gap_after = k > 0 ? steps_[k - 1] : first;
      break;
    }
  }
  const std::string advice =
      "replay needs every step from step 1, because it starts the participant from its initial "
      "state; record with --record-every 1 and without --record-steps (or --record-steps 1:B). "
      "to replay a trace from step A > 1 (--record-steps A:B), give the run's checkpoint of step "
      "A - 1 with --restart DIR/checkpoint_{A-1}.h5";
  if (first != first_step) {
    why << "trace '" << path_ << "' starts at step " << first << ", the replay at step " << first_step
        << " (record_first = "
        << trace::read_int_attribute(file_, "record_first") << ", record_every = "
        << trace::read_int_attribute(file_, "record_every") << "): " << advice;
    return why.str();
  }
  if (gap_after >= 0) {
    why << "trace '" << path_ << "' has gaps (record_every = "
        << trace::read_int_attribute(file_, "record_every") << "; the step after " << gap_after
        << " is missing): " << advice;
    return why.str();
  }
  return {};
}

}  // namespace lbmlsm::coupler
