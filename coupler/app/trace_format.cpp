#include "trace_format.hpp"

#include <google/protobuf/descriptor.h>

#include <algorithm>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm::coupler::trace {

namespace pb = google::protobuf;

std::string role_key(bool solid) { return solid ? "solid" : "fluid"; }

namespace {

void collect_columns(const pb::Descriptor& d, const std::string& prefix, std::vector<std::string>& out) {
  for (int i = 0; i < d.field_count(); ++i) {
    const pb::FieldDescriptor& f = *d.field(i);
    if (f.is_repeated()) continue;
    if (f.cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
      collect_columns(*f.message_type(), prefix + f.name() + ".", out);
    } else if (f.cpp_type() != pb::FieldDescriptor::CPPTYPE_STRING) {
      out.push_back(prefix + f.name());
    }
  }
}

void collect_values(const pb::Message& m, std::vector<double>& out) {
  const pb::Descriptor& d = *m.GetDescriptor();
  const pb::Reflection& r = *m.GetReflection();
  for (int i = 0; i < d.field_count(); ++i) {
    const pb::FieldDescriptor* f = d.field(i);
    if (f->is_repeated()) continue;
    switch (f->cpp_type()) {
      case pb::FieldDescriptor::CPPTYPE_MESSAGE: collect_values(r.GetMessage(m, f), out); break;
      case pb::FieldDescriptor::CPPTYPE_DOUBLE: out.push_back(r.GetDouble(m, f)); break;
      case pb::FieldDescriptor::CPPTYPE_FLOAT: out.push_back(r.GetFloat(m, f)); break;
      case pb::FieldDescriptor::CPPTYPE_INT64: out.push_back(static_cast<double>(r.GetInt64(m, f))); break;
      case pb::FieldDescriptor::CPPTYPE_INT32: out.push_back(r.GetInt32(m, f)); break;
      case pb::FieldDescriptor::CPPTYPE_UINT64: out.push_back(static_cast<double>(r.GetUInt64(m, f))); break;
      case pb::FieldDescriptor::CPPTYPE_UINT32: out.push_back(r.GetUInt32(m, f)); break;
      case pb::FieldDescriptor::CPPTYPE_BOOL: out.push_back(r.GetBool(m, f) ? 1.0 : 0.0); break;
      case pb::FieldDescriptor::CPPTYPE_ENUM: out.push_back(r.GetEnumValue(m, f)); break;
      case pb::FieldDescriptor::CPPTYPE_STRING: break;
    }
  }
}

}  // namespace

std::vector<std::string> observable_columns(const pb::Descriptor& descriptor) {
  std::vector<std::string> out;
  collect_columns(descriptor, "", out);
  return out;
}

std::vector<double> flatten_observables(const pb::Message& message) {
  std::vector<double> out;
  collect_values(message, out);
  return out;
}

namespace {
template <class T>
void write_scalar_attribute(hid_t object, const std::string& name, hid_t file_type, hid_t memory_type,
                            T value) {
  hid_t space = H5Screate(H5S_SCALAR);
  if (H5Aexists(object, name.c_str()) > 0) H5Adelete(object, name.c_str());
  hid_t attribute = H5Acreate2(object, name.c_str(), file_type, space, H5P_DEFAULT, H5P_DEFAULT);
  LBMLSM_CHECK(attribute >= 0, "cannot create HDF5 attribute " << name);
  H5Awrite(attribute, memory_type, &value);
  H5Aclose(attribute);
  H5Sclose(space);
}
}  // namespace

void write_int_attribute(hid_t object, const std::string& name, long long value) {
  write_scalar_attribute<long long>(object, name, H5T_STD_I64LE, H5T_NATIVE_LLONG, value);
}

void write_double_attribute(hid_t object, const std::string& name, double value) {
  write_scalar_attribute<double>(object, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, value);
}

bool has_attribute(hid_t object, const std::string& name) {
  return H5Aexists(object, name.c_str()) > 0;
}

std::string read_string_attribute(hid_t object, const std::string& name) {
  LBMLSM_CHECK(has_attribute(object, name), "the trace has no attribute '" << name << "'");
  hid_t attribute = H5Aopen(object, name.c_str(), H5P_DEFAULT);
  hid_t type = H5Aget_type(attribute);
  std::string value;
  if (H5Tis_variable_str(type) > 0) {
    char* text = nullptr;
    hid_t memory = H5Tcopy(H5T_C_S1);
    H5Tset_size(memory, H5T_VARIABLE);
    H5Aread(attribute, memory, &text);
    if (text) value = text;
    H5free_memory(text);
    H5Tclose(memory);
  } else {
    const std::size_t size = H5Tget_size(type);
    std::string buffer(size, '\0');
    H5Aread(attribute, type, buffer.data());
    value = buffer.substr(0, buffer.find('\0'));
  }
  H5Tclose(type);
  H5Aclose(attribute);
  return value;
}

long long read_int_attribute(hid_t object, const std::string& name) {
  LBMLSM_CHECK(has_attribute(object, name), "the trace has no attribute '" << name << "'");
  long long value = 0;
  hid_t attribute = H5Aopen(object, name.c_str(), H5P_DEFAULT);
  H5Aread(attribute, H5T_NATIVE_LLONG, &value);
  H5Aclose(attribute);
  return value;
}

double read_double_attribute(hid_t object, const std::string& name) {
  LBMLSM_CHECK(has_attribute(object, name), "the trace has no attribute '" << name << "'");
  double value = 0;
  hid_t attribute = H5Aopen(object, name.c_str(), H5P_DEFAULT);
  H5Aread(attribute, H5T_NATIVE_DOUBLE, &value);
  H5Aclose(attribute);
  return value;
}

void write_bytes_dataset(hid_t parent, const std::string& name, const std::string& bytes,
                         const std::string& message_type) {
  const hsize_t size = bytes.size();
  hid_t space = H5Screate_simple(1, &size, nullptr);
  hid_t properties = H5Pcreate(H5P_DATASET_CREATE);
  if (size > 0) {
    const hsize_t chunk = std::min<hsize_t>(size, 1 << 20);
    H5Pset_chunk(properties, 1, &chunk);
    H5Pset_deflate(properties, 1);
  }
  hid_t dataset = H5Dcreate2(parent, name.c_str(), H5T_STD_U8LE, space, H5P_DEFAULT, properties,
                             H5P_DEFAULT);
  H5Pclose(properties);
  LBMLSM_CHECK(dataset >= 0, "cannot create dataset " << name << " in the trace");
  herr_t status = size > 0 ? H5Dwrite(dataset, H5T_NATIVE_UCHAR, H5S_ALL, H5S_ALL, H5P_DEFAULT,
                                      bytes.data())
                           : 0;
  write_string_attribute(dataset, "message", message_type);
  H5Dclose(dataset);
  H5Sclose(space);
  LBMLSM_CHECK(status >= 0, "cannot write dataset " << name << " in the trace");
}

std::string read_bytes_dataset(hid_t parent, const std::string& name) {
  LBMLSM_CHECK(H5Lexists(parent, name.c_str(), H5P_DEFAULT) > 0,
               "the trace has no dataset '" << name << "'");
  hid_t dataset = H5Dopen2(parent, name.c_str(), H5P_DEFAULT);
  hid_t space = H5Dget_space(dataset);
  const hssize_t size = H5Sget_simple_extent_npoints(space);
  std::string bytes(static_cast<std::size_t>(size), '\0');
  herr_t status = size > 0 ? H5Dread(dataset, H5T_NATIVE_UCHAR, H5S_ALL, H5S_ALL, H5P_DEFAULT,
                                     bytes.data())
                           : 0;
  H5Sclose(space);
  H5Dclose(dataset);
  LBMLSM_CHECK(status >= 0, "cannot read dataset " << name << " of the trace");
  return bytes;
}

hid_t open_read_only(const std::string& path) {
  hid_t access = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_file_locking(access, false, true);
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, access);
  H5Pclose(access);
  LBMLSM_CHECK(file >= 0, "cannot open trace '" << path << "' (not an HDF5 file?)");
  return file;
}

}  // namespace lbmlsm::coupler::trace
