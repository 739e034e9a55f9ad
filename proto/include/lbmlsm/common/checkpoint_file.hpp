#pragma once
/// @file checkpoint_file.hpp
/// One HDF5 file of a checkpoint (docs/output.md, "Checkpoints"): named float64 / int64 / uint8
/// datasets ("solid/positions", groups created on demand) and scalar attributes on the root.
///
/// Writing is atomic: the data go to PATH.partial, and close() renames it to PATH only after
/// the HDF5 file was flushed and closed, so a run killed while checkpointing never leaves a
/// truncated file under the final name. Reading checks every dataset's size and names the file
/// and the dataset in the error, so a checkpoint of another scene is refused, not misread.
#include <hdf5.h>

#include <cstdint>
#include <string>
#include <vector>

namespace lbmlsm {

class CheckpointFile {
 public:
  enum class Mode { kCreate, kRead };

  /// kCreate: creates PATH.partial (truncating); kRead: opens PATH read-only.
  /// @throws lbmlsm::Error if the file cannot be created or opened.
  CheckpointFile(std::string path, Mode mode);
  /// Closes without renaming a file being created unless close() was called: an exception
  /// during writing leaves only PATH.partial.
  ~CheckpointFile();
  CheckpointFile(const CheckpointFile&) = delete;
  CheckpointFile& operator=(const CheckpointFile&) = delete;

  const std::string& path() const { return path_; }

  // ---- writing (kCreate) ----------------------------------------------------------------
  /// A 1-D dataset, or 2-D [size/width, width] when width > 1.
  void write(const std::string& name, const std::vector<double>& values, int width = 1);
  void write(const std::string& name, const std::vector<std::int64_t>& values);
  void write(const std::string& name, const std::vector<std::uint8_t>& values);
  /// Arbitrary bytes (e.g. a serialized protobuf message) as a uint8 dataset.
  void write_bytes(const std::string& name, const std::string& bytes);
  void set_attribute(const std::string& name, std::int64_t value);
  void set_attribute(const std::string& name, const std::string& value);
  /// An HDF5 external link NAME -> FILE:/OBJECT; FILE is stored as given (relative names are
  /// resolved by HDF5 against this file's directory when read).
  void link_external(const std::string& name, const std::string& file, const std::string& object);
  /// Flushes, closes and renames PATH.partial to PATH.
  void close();

  // ---- reading (kRead) --------------------------------------------------------------------
  bool has(const std::string& name) const;
  /// Reads a float64 dataset; `expected_size` (values, not rows) is checked unless it is −1.
  std::vector<double> read_doubles(const std::string& name, std::int64_t expected_size = -1) const;
  std::vector<std::int64_t> read_int64s(const std::string& name, std::int64_t expected_size = -1) const;
  std::vector<std::uint8_t> read_uint8s(const std::string& name, std::int64_t expected_size = -1) const;
  std::string read_bytes(const std::string& name) const;
  std::int64_t int_attribute(const std::string& name) const;
  std::string string_attribute(const std::string& name) const;

 private:
  hid_t create_dataset(const std::string& name, hid_t type, int rank, const hsize_t* dims);
  hid_t open_dataset(const std::string& name, std::int64_t expected_size, std::int64_t* size) const;
  void write_raw(const std::string& name, hid_t file_type, hid_t memory_type, const void* data,
                 int rank, const hsize_t* dims);
  template <class T>
  std::vector<T> read_array(const std::string& name, std::int64_t expected_size, hid_t memory_type) const;

  std::string path_;
  Mode mode_;
  hid_t file_ = -1;
};

}  // namespace lbmlsm
