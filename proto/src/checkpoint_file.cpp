#include "lbmlsm/common/checkpoint_file.hpp"

#include <cstdio>
#include <filesystem>

#include "lbmlsm/common/check.hpp"
#include "lbmlsm/common/hdf5_attribute.hpp"

namespace lbmlsm {

namespace {

/// Creates the groups of "a/b/c" (all but the last component) if they do not exist.
void create_parent_groups(hid_t file, const std::string& name) {
  for (std::size_t slash = name.find('/'); slash != std::string::npos; slash = name.find('/', slash + 1)) {
    const std::string group = name.substr(0, slash);
    if (H5Lexists(file, group.c_str(), H5P_DEFAULT) > 0) continue;
    hid_t g = H5Gcreate2(file, group.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    LBMLSM_CHECK(g >= 0, "cannot create HDF5 group " << group);
    H5Gclose(g);
  }
}

}  // namespace

CheckpointFile::CheckpointFile(std::string path, Mode mode) : path_(std::move(path)), mode_(mode) {
  hid_t access = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_file_locking(access, false, true);
  if (mode == Mode::kCreate) {
    file_ = H5Fcreate((path_ + ".partial").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access);
    H5Pclose(access);
    LBMLSM_CHECK(file_ >= 0, "cannot create the checkpoint file '" << path_ << ".partial'");
  } else {
    H5E_BEGIN_TRY { file_ = H5Fopen(path_.c_str(), H5F_ACC_RDONLY, access); }
    H5E_END_TRY;
    H5Pclose(access);
    LBMLSM_CHECK(file_ >= 0, "cannot open the checkpoint file '"
                                 << path_ << "'"
                                 << (std::filesystem::exists(path_) ? " (not an HDF5 file?)"
                                                                    : " (no such file)"));
  }
}

CheckpointFile::~CheckpointFile() {
  if (file_ >= 0) H5Fclose(file_);
}

hid_t CheckpointFile::create_dataset(const std::string& name, hid_t type, int rank, const hsize_t* dims) {
  LBMLSM_ASSERT(mode_ == Mode::kCreate && file_ >= 0);
  create_parent_groups(file_, name);
  hid_t space = H5Screate_simple(rank, dims, nullptr);
  hid_t dataset = H5Dcreate2(file_, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  H5Sclose(space);
  LBMLSM_CHECK(dataset >= 0, "cannot create dataset " << name << " in '" << path_ << ".partial'");
  return dataset;
}

void CheckpointFile::write(const std::string& name, const std::vector<double>& values, int width) {
  LBMLSM_ASSERT(width >= 1 && values.size() % static_cast<std::size_t>(width) == 0);
  const hsize_t dims[2] = {values.size() / static_cast<hsize_t>(width), static_cast<hsize_t>(width)};
  write_raw(name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, values.data(), width > 1 ? 2 : 1, dims);
}

void CheckpointFile::write_raw(const std::string& name, hid_t file_type, hid_t memory_type,
                               const void* data, int rank, const hsize_t* dims) {
  hid_t dataset = create_dataset(name, file_type, rank, dims);
  const herr_t status = dims[0] == 0 ? 0 : H5Dwrite(dataset, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  H5Dclose(dataset);
  LBMLSM_CHECK(status >= 0, "cannot write dataset " << name << " to '" << path_ << ".partial'");
}

void CheckpointFile::write(const std::string& name, const std::vector<std::int64_t>& values) {
  const hsize_t dims[1] = {values.size()};
  write_raw(name, H5T_STD_I64LE, H5T_NATIVE_INT64, values.data(), 1, dims);
}

void CheckpointFile::write(const std::string& name, const std::vector<std::uint8_t>& values) {
  const hsize_t dims[1] = {values.size()};
  write_raw(name, H5T_STD_U8LE, H5T_NATIVE_UINT8, values.data(), 1, dims);
}

void CheckpointFile::write_bytes(const std::string& name, const std::string& bytes) {
  write(name, std::vector<std::uint8_t>(bytes.begin(), bytes.end()));
}

void CheckpointFile::set_attribute(const std::string& name, std::int64_t value) {
  hid_t space = H5Screate(H5S_SCALAR);
  hid_t attribute = H5Acreate2(file_, name.c_str(), H5T_STD_I64LE, space, H5P_DEFAULT, H5P_DEFAULT);
  LBMLSM_CHECK(attribute >= 0, "cannot create attribute " << name << " in '" << path_ << "'");
  H5Awrite(attribute, H5T_NATIVE_INT64, &value);
  H5Aclose(attribute);
  H5Sclose(space);
}

void CheckpointFile::set_attribute(const std::string& name, const std::string& value) {
  write_string_attribute(file_, name, value);
}

void CheckpointFile::link_external(const std::string& name, const std::string& file,
                                   const std::string& object) {
  create_parent_groups(file_, name);
  LBMLSM_CHECK(H5Lcreate_external(file.c_str(), object.c_str(), file_, name.c_str(), H5P_DEFAULT,
                                  H5P_DEFAULT) >= 0,
               "cannot create the external link " << name << " -> " << file << ":" << object);
}

void CheckpointFile::close() {
  LBMLSM_ASSERT(mode_ == Mode::kCreate);
  if (file_ < 0) return;
  const herr_t flushed = H5Fflush(file_, H5F_SCOPE_GLOBAL);
  const herr_t closed = H5Fclose(file_);
  file_ = -1;
  LBMLSM_CHECK(flushed >= 0 && closed >= 0, "cannot write the checkpoint file '" << path_ << ".partial'");
  std::error_code error;
  std::filesystem::rename(path_ + ".partial", path_, error);
  LBMLSM_CHECK(!error, "cannot rename '" << path_ << ".partial' to '" << path_ << "': " << error.message());
}

bool CheckpointFile::has(const std::string& name) const {
  // Each component must exist for H5Lexists not to fail on the deeper ones.
  for (std::size_t slash = name.find('/'); ; slash = name.find('/', slash + 1)) {
    const std::string prefix = slash == std::string::npos ? name : name.substr(0, slash);
    htri_t exists;
    H5E_BEGIN_TRY { exists = H5Lexists(file_, prefix.c_str(), H5P_DEFAULT); }
    H5E_END_TRY;
    if (exists <= 0) return false;
    if (slash == std::string::npos) return true;
  }
}

hid_t CheckpointFile::open_dataset(const std::string& name, std::int64_t expected_size,
                                   std::int64_t* size) const {
  LBMLSM_CHECK(has(name), "the checkpoint file '" << path_ << "' has no dataset " << name
                                                 << " (written by another solver or version?)");
  hid_t dataset;
  H5E_BEGIN_TRY { dataset = H5Dopen2(file_, name.c_str(), H5P_DEFAULT); }
  H5E_END_TRY;
  LBMLSM_CHECK(dataset >= 0, "cannot open dataset " << name << " of the checkpoint '" << path_
                                                   << "' (a missing external file?)");
  hid_t space = H5Dget_space(dataset);
  *size = H5Sget_simple_extent_npoints(space);
  H5Sclose(space);
  if (expected_size >= 0 && *size != expected_size) {
    H5Dclose(dataset);
    LBMLSM_CHECK(false, "the checkpoint '" << path_ << "' holds " << *size << " values in " << name
                                           << " where this scene needs " << expected_size
                                           << ": it was written for another scene");
  }
  return dataset;
}

template <class T>
std::vector<T> CheckpointFile::read_array(const std::string& name, std::int64_t expected_size,
                                          hid_t memory_type) const {
  std::int64_t size = 0;
  hid_t dataset = open_dataset(name, expected_size, &size);
  std::vector<T> values(static_cast<std::size_t>(size));
  const herr_t status =
      size == 0 ? 0 : H5Dread(dataset, memory_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
  H5Dclose(dataset);
  LBMLSM_CHECK(status >= 0, "cannot read " << name << " from the checkpoint '" << path_ << "'");
  return values;
}

std::vector<double> CheckpointFile::read_doubles(const std::string& name, std::int64_t expected_size) const {
  return read_array<double>(name, expected_size, H5T_NATIVE_DOUBLE);
}

std::vector<std::int64_t> CheckpointFile::read_int64s(const std::string& name, std::int64_t expected_size) const {
  return read_array<std::int64_t>(name, expected_size, H5T_NATIVE_INT64);
}

std::vector<std::uint8_t> CheckpointFile::read_uint8s(const std::string& name, std::int64_t expected_size) const {
  return read_array<std::uint8_t>(name, expected_size, H5T_NATIVE_UINT8);
}

std::string CheckpointFile::read_bytes(const std::string& name) const {
  const auto bytes = read_uint8s(name);
  return std::string(bytes.begin(), bytes.end());
}

std::int64_t CheckpointFile::int_attribute(const std::string& name) const {
  LBMLSM_CHECK(H5Aexists(file_, name.c_str()) > 0,
               "the checkpoint '" << path_ << "' has no attribute " << name << " (not a lbmlsm checkpoint?)");
  hid_t attribute = H5Aopen(file_, name.c_str(), H5P_DEFAULT);
  std::int64_t value = 0;
  const herr_t status = H5Aread(attribute, H5T_NATIVE_INT64, &value);
  H5Aclose(attribute);
  LBMLSM_CHECK(status >= 0, "cannot read attribute " << name << " of '" << path_ << "'");
  return value;
}

std::string CheckpointFile::string_attribute(const std::string& name) const {
  LBMLSM_CHECK(H5Aexists(file_, name.c_str()) > 0,
               "the checkpoint '" << path_ << "' has no attribute " << name << " (not a lbmlsm checkpoint?)");
  hid_t attribute = H5Aopen(file_, name.c_str(), H5P_DEFAULT);
  hid_t type = H5Aget_type(attribute);
  const std::size_t size = H5Tget_size(type);
  std::string value(size, '\0');
  hid_t memory = H5Tcopy(H5T_C_S1);
  H5Tset_size(memory, size);
  H5Tset_strpad(memory, H5T_STR_NULLTERM);
  const herr_t status = H5Aread(attribute, memory, value.data());
  H5Tclose(memory);
  H5Tclose(type);
  H5Aclose(attribute);
  LBMLSM_CHECK(status >= 0, "cannot read attribute " << name << " of '" << path_ << "'");
  value.resize(value.find('\0') == std::string::npos ? value.size() : value.find('\0'));
  return value;
}

}  // namespace lbmlsm
