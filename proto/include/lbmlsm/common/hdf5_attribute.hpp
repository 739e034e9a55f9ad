#pragma once
/// @file hdf5_attribute.hpp
/// The one HDF5 string-attribute writer of the project's files (observables, fields,
/// checkpoints, traces): a scalar, null-terminated fixed-length string, replacing an attribute
/// of the same name.
#include <hdf5.h>

#include <string>

namespace lbmlsm {

/// Writes `value` as attribute `name` of `object` (a file, group or dataset).
/// @throws lbmlsm::Error if the attribute cannot be created or written.
void write_string_attribute(hid_t object, const std::string& name, const std::string& value);

}  // namespace lbmlsm
