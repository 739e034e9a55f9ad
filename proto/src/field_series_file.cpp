#include "lbmlsm/common/field_series_file.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "lbmlsm/common/check.hpp"

namespace lbmlsm {

FieldSeriesFile::FieldSeriesFile(const std::string& directory, const std::string& name)
    : directory_(directory), name_(name) {
  std::filesystem::create_directories(directory);
  const std::string path = (std::filesystem::path(directory) / (name + ".h5")).string();
  // No HDF5 file lock: a user may open the file (h5py, ParaView) while the run goes on; every
  // flush leaves it consistent.
  hid_t access = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_file_locking(access, false, true);
  file_ = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, access);
  H5Pclose(access);
  LBMLSM_CHECK(file_ >= 0, "cannot create HDF5 file '" << path << "'");
}

FieldSeriesFile::~FieldSeriesFile() {
  if (group_ >= 0) H5Gclose(group_);
  if (file_ >= 0) H5Fclose(file_);
}

std::string FieldSeriesFile::group_name(std::int64_t step) const {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "step_%09lld", static_cast<long long>(step));
  return buffer;
}

void FieldSeriesFile::begin_lattice_snapshot(std::int64_t step, double time,
                                             const std::array<int, 3>& dims,
                                             const Eigen::Vector3d& origin) {
  LBMLSM_ASSERT(!open_);
  group_ = H5Gcreate2(file_, group_name(step).c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  LBMLSM_CHECK(group_ >= 0, "cannot create snapshot group for step " << step << " (written twice?)");
  snapshots_.push_back({step, time, true, dims, origin, 0, {}});
  open_ = true;
}

void FieldSeriesFile::begin_point_snapshot(std::int64_t step, double time,
                                           const std::vector<float>& xyz) {
  LBMLSM_ASSERT(!open_);
  group_ = H5Gcreate2(file_, group_name(step).c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  LBMLSM_CHECK(group_ >= 0, "cannot create snapshot group for step " << step << " (written twice?)");
  snapshots_.push_back({step, time, false, {0, 0, 0}, Eigen::Vector3d::Zero(), xyz.size() / 3, {}});
  open_ = true;
  write_dataset("points", xyz, 3);
}

void FieldSeriesFile::write_dataset(const std::string& name, const std::vector<float>& values,
                                    int width) {
  const hsize_t n = values.size() / static_cast<std::size_t>(width);
  hsize_t dims[2] = {n, static_cast<hsize_t>(width)};
  hid_t space = H5Screate_simple(width == 1 ? 1 : 2, dims, nullptr);
  hid_t properties = H5Pcreate(H5P_DATASET_CREATE);
  if (n > 0) {
    hsize_t chunk[2] = {std::min<hsize_t>(n, 1 << 16), static_cast<hsize_t>(width)};
    H5Pset_chunk(properties, width == 1 ? 1 : 2, chunk);
    H5Pset_deflate(properties, 1);
  }
  hid_t dataset = H5Dcreate2(group_, name.c_str(), H5T_IEEE_F32LE, space, H5P_DEFAULT, properties,
                             H5P_DEFAULT);
  LBMLSM_CHECK(dataset >= 0, "cannot create field dataset " << name);
  if (n > 0) H5Dwrite(dataset, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, values.data());
  H5Dclose(dataset);
  H5Pclose(properties);
  H5Sclose(space);
}

void FieldSeriesFile::add_scalar(const std::string& name, const std::vector<float>& values) {
  LBMLSM_ASSERT(open_);
  write_dataset(name, values, 1);
  snapshots_.back().attributes.push_back({name, false});
}

void FieldSeriesFile::add_vector(const std::string& name, const std::vector<float>& values) {
  LBMLSM_ASSERT(open_);
  write_dataset(name, values, 3);
  snapshots_.back().attributes.push_back({name, true});
}

void FieldSeriesFile::end_snapshot() {
  LBMLSM_ASSERT(open_);
  H5Gclose(group_);
  group_ = -1;
  open_ = false;
  H5Fflush(file_, H5F_SCOPE_GLOBAL);
  write_xdmf();
}

void FieldSeriesFile::write_xdmf() const {
  const std::string h5 = name_ + ".h5";
  std::ostringstream x;
  x << "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n"
    << "<Xdmf Version=\"2.0\">\n <Domain>\n"
    << "  <Grid Name=\"" << name_ << "\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (const Snapshot& s : snapshots_) {
    const std::string g = group_name(s.step);
    x << "   <Grid Name=\"" << g << "\" GridType=\"Uniform\">\n"
      << "    <Time Value=\"" << s.time << "\"/>\n";
    std::string dims;
    std::size_t count;
    if (s.lattice) {
      // XDMF lists dimensions slowest first: z y x.
      dims = std::to_string(s.dims[2]) + " " + std::to_string(s.dims[1]) + " " + std::to_string(s.dims[0]);
      count = static_cast<std::size_t>(s.dims[0]) * s.dims[1] * s.dims[2];
      x << "    <Topology TopologyType=\"3DCoRectMesh\" Dimensions=\"" << dims << "\"/>\n"
        << "    <Geometry GeometryType=\"ORIGIN_DXDYDZ\">\n"
        << "     <DataItem Format=\"XML\" Dimensions=\"3\">" << s.origin.z() << " " << s.origin.y()
        << " " << s.origin.x() << "</DataItem>\n"
        << "     <DataItem Format=\"XML\" Dimensions=\"3\">1 1 1</DataItem>\n"
        << "    </Geometry>\n";
    } else {
      count = s.points;
      dims = std::to_string(count);
      x << "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << count << "\"/>\n"
        << "    <Geometry GeometryType=\"XYZ\">\n"
        << "     <DataItem Format=\"HDF\" NumberType=\"Float\" Precision=\"4\" Dimensions=\"" << count
        << " 3\">" << h5 << ":/" << g << "/points</DataItem>\n"
        << "    </Geometry>\n";
    }
    for (const Attribute& a : s.attributes) {
      x << "    <Attribute Name=\"" << a.name << "\" AttributeType=\"" << (a.vector ? "Vector" : "Scalar")
        << "\" Center=\"Node\">\n"
        << "     <DataItem Format=\"HDF\" NumberType=\"Float\" Precision=\"4\" Dimensions=\"" << dims
        << (a.vector ? " 3" : "") << "\">" << h5 << ":/" << g << "/" << a.name << "</DataItem>\n"
        << "    </Attribute>\n";
    }
    (void)count;
    x << "   </Grid>\n";
  }
  x << "  </Grid>\n </Domain>\n</Xdmf>\n";
  const auto path = std::filesystem::path(directory_) / (name_ + ".xmf");
  const auto temporary = path.string() + ".tmp";
  {
    std::ofstream out(temporary);
    LBMLSM_CHECK(out.good(), "cannot write " << temporary);
    out << x.str();
  }
  std::filesystem::rename(temporary, path);
}

}  // namespace lbmlsm
