#include "lbmlsm/common/time_series_file.hpp"

#include <cmath>
#include <cstdint>
#include <limits>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/common/hdf5_attribute.hpp"

namespace lbmlsm {


TimeSeriesFile::TimeSeriesFile(const std::string& path, const std::string& group) {
  // No HDF5 file lock: a user may open the file (h5py, ParaView) while the run goes on; every
  // flush leaves it consistent.
  hid_t access = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_file_locking(access, false, true);
  file_ = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access);
  H5Pclose(access);
  LBMLSM_CHECK(file_ >= 0, "cannot create HDF5 file '" << path << "'");
  group_ = H5Gcreate2(file_, group.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  LBMLSM_CHECK(group_ >= 0, "cannot create group /" << group << " in '" << path << "'");
}

TimeSeriesFile::~TimeSeriesFile() {
  try {
    flush();
  } catch (...) {
  }
  for (auto& c : columns_)
    if (c.dataset >= 0) H5Dclose(c.dataset);
  if (group_ >= 0) H5Gclose(group_);
  if (file_ >= 0) H5Fclose(file_);
}

int TimeSeriesFile::add_column(const std::string& name, int width, const std::string& unit,
                               const std::string& description, bool integer) {
  LBMLSM_CHECK(rows() == 0, "column " << name << " declared after the first row");
  LBMLSM_ASSERT(width >= 1);
  Column c;
  c.name = name;
  c.width = width;
  c.integer = integer;
  const int rank = width == 1 ? 1 : 2;
  hsize_t dims[2] = {0, static_cast<hsize_t>(width)};
  hsize_t max_dims[2] = {H5S_UNLIMITED, static_cast<hsize_t>(width)};
  hsize_t chunk[2] = {1024, static_cast<hsize_t>(width)};
  hid_t space = H5Screate_simple(rank, dims, max_dims);
  hid_t properties = H5Pcreate(H5P_DATASET_CREATE);
  H5Pset_chunk(properties, rank, chunk);
  c.dataset = H5Dcreate2(group_, name.c_str(), integer ? H5T_STD_I64LE : H5T_IEEE_F64LE, space,
                         H5P_DEFAULT, properties, H5P_DEFAULT);
  H5Pclose(properties);
  H5Sclose(space);
  LBMLSM_CHECK(c.dataset >= 0, "cannot create dataset " << name);
  write_string_attribute(c.dataset, "unit", unit);
  write_string_attribute(c.dataset, "description", description);
  c.current.assign(width, integer ? 0.0 : std::numeric_limits<double>::quiet_NaN());
  columns_.push_back(std::move(c));
  return static_cast<int>(columns_.size()) - 1;
}

void TimeSeriesFile::set(int column, const double* values) {
  LBMLSM_ASSERT(column >= 0 && column < static_cast<int>(columns_.size()));
  Column& c = columns_[column];
  for (int k = 0; k < c.width; ++k) c.current[k] = values[k];
}

void TimeSeriesFile::commit_row() {
  for (auto& c : columns_) {
    c.buffer.insert(c.buffer.end(), c.current.begin(), c.current.end());
    std::fill(c.current.begin(), c.current.end(),
              c.integer ? 0.0 : std::numeric_limits<double>::quiet_NaN());
  }
  ++buffered_rows_;
}

void TimeSeriesFile::flush() {
  if (file_ < 0) return;
  if (buffered_rows_ > 0) {
    for (auto& c : columns_) {
      const int rank = c.width == 1 ? 1 : 2;
      hsize_t new_dims[2] = {rows_written_ + buffered_rows_, static_cast<hsize_t>(c.width)};
      H5Dset_extent(c.dataset, new_dims);
      hid_t file_space = H5Dget_space(c.dataset);
      hsize_t start[2] = {rows_written_, 0};
      hsize_t count[2] = {buffered_rows_, static_cast<hsize_t>(c.width)};
      H5Sselect_hyperslab(file_space, H5S_SELECT_SET, start, nullptr, count, nullptr);
      hid_t memory_space = H5Screate_simple(rank, count, nullptr);
      herr_t status;
      if (c.integer) {
        std::vector<std::int64_t> values(c.buffer.size());
        for (std::size_t i = 0; i < values.size(); ++i)
          values[i] = static_cast<std::int64_t>(std::llround(c.buffer[i]));
        status = H5Dwrite(c.dataset, H5T_NATIVE_INT64, memory_space, file_space, H5P_DEFAULT,
                          values.data());
      } else {
        status = H5Dwrite(c.dataset, H5T_NATIVE_DOUBLE, memory_space, file_space, H5P_DEFAULT,
                          c.buffer.data());
      }
      H5Sclose(memory_space);
      H5Sclose(file_space);
      LBMLSM_CHECK(status >= 0, "cannot write dataset " << c.name);
      c.buffer.clear();
    }
    rows_written_ += buffered_rows_;
    buffered_rows_ = 0;
  }
  H5Fflush(file_, H5F_SCOPE_GLOBAL);
}

void TimeSeriesFile::set_root_attribute(const std::string& name, const std::string& value) {
  write_string_attribute(file_, name, value);
}

}  // namespace lbmlsm
