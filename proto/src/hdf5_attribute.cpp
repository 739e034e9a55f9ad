#include "lbmlsm/common/hdf5_attribute.hpp"

#include "lbmlsm/common/check.hpp"

namespace lbmlsm {

void write_string_attribute(hid_t object, const std::string& name, const std::string& value) {
  hid_t type = H5Tcopy(H5T_C_S1);
  H5Tset_size(type, value.size() + 1);  // room for the terminator of H5T_STR_NULLTERM
  H5Tset_strpad(type, H5T_STR_NULLTERM);
  hid_t space = H5Screate(H5S_SCALAR);
  if (H5Aexists(object, name.c_str()) > 0) H5Adelete(object, name.c_str());
  hid_t attribute = H5Acreate2(object, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT);
  const herr_t status = attribute >= 0 ? H5Awrite(attribute, type, value.c_str()) : -1;
  if (attribute >= 0) H5Aclose(attribute);
  H5Sclose(space);
  H5Tclose(type);
  LBMLSM_CHECK(status >= 0, "cannot write HDF5 attribute " << name);
}

}  // namespace lbmlsm
