#pragma once
/// @file time_series_file.hpp
/// An HDF5 file of time series: one extendible, chunked dataset per column under one group
/// (e.g. /observables/step, /observables/mean_velocity[n,3]). Rows are buffered in memory and
/// written by flush(); after flush() returns the file on disk is complete and readable, so a run
/// that dies later leaves every flushed row behind.
#include <hdf5.h>

#include <string>
#include <vector>

namespace lbmlsm {

class TimeSeriesFile {
 public:
  /// Creates (truncates) `path` with group `group`.
  TimeSeriesFile(const std::string& path, const std::string& group);
  ~TimeSeriesFile();
  TimeSeriesFile(const TimeSeriesFile&) = delete;
  TimeSeriesFile& operator=(const TimeSeriesFile&) = delete;

  /// Declares a column before the first row; returns its index. width 1 gives a 1-D dataset
  /// [n], width w > 1 a 2-D dataset [n, w]. integer columns are stored as int64.
  int add_column(const std::string& name, int width, const std::string& unit,
                 const std::string& description, bool integer = false);

  /// Sets column `column` of the current row (width values).
  void set(int column, const double* values);
  void set(int column, double value) { set(column, &value); }
  /// Ends the current row; unset columns hold NaN (or 0 for integer columns).
  void commit_row();

  /// Writes buffered rows and flushes the HDF5 file to disk.
  void flush();

  /// A string attribute on the root group (e.g. the scene text).
  void set_root_attribute(const std::string& name, const std::string& value);

  std::size_t rows() const { return rows_written_ + buffered_rows_; }

 private:
  struct Column {
    std::string name;
    int width;
    bool integer;
    hid_t dataset = -1;
    std::vector<double> buffer;  // buffered_rows_ * width values
    std::vector<double> current;
  };
  hid_t file_ = -1;
  hid_t group_ = -1;
  std::vector<Column> columns_;
  std::size_t rows_written_ = 0;
  std::size_t buffered_rows_ = 0;
};

}  // namespace lbmlsm
