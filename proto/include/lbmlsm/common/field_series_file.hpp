#pragma once
/// @file field_series_file.hpp
/// Field snapshots that ParaView opens: DIR/NAME.h5 holds one group per snapshot
/// (/step_000100/...) and DIR/NAME.xmf is an XDMF 2 temporal collection pointing into it,
/// rewritten after every snapshot so that it always describes complete data.
///
/// Two kinds of geometry: a structured lattice (3DCoRectMesh, nodes at origin + (i, j, k)Δx,
/// x fastest) for the fluid, and a point cloud (Polyvertex) for the solid's nodes.
/// Values are stored as float32: snapshots are for looking at, observables.h5 keeps float64.
#include <hdf5.h>

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

namespace lbmlsm {

class FieldSeriesFile {
 public:
  FieldSeriesFile(const std::string& directory, const std::string& name);
  ~FieldSeriesFile();
  FieldSeriesFile(const FieldSeriesFile&) = delete;
  FieldSeriesFile& operator=(const FieldSeriesFile&) = delete;

  /// Starts a snapshot on a structured lattice of dims[0] × dims[1] × dims[2] nodes.
  void begin_lattice_snapshot(std::int64_t step, double time, const std::array<int, 3>& dims,
                              const Eigen::Vector3d& origin);
  /// Starts a snapshot on n points; `xyz` holds 3n coordinates.
  void begin_point_snapshot(std::int64_t step, double time, const std::vector<float>& xyz);
  /// One value per node/point.
  void add_scalar(const std::string& name, const std::vector<float>& values);
  /// Three values per node/point, node-major.
  void add_vector(const std::string& name, const std::vector<float>& values);
  /// Closes the snapshot, flushes the HDF5 file and rewrites the XDMF index.
  void end_snapshot();

  int snapshots() const { return static_cast<int>(snapshots_.size()); }

 private:
  struct Attribute {
    std::string name;
    bool vector;
  };
  struct Snapshot {
    std::int64_t step;
    double time;
    bool lattice;
    std::array<int, 3> dims;
    Eigen::Vector3d origin;
    std::size_t points;
    std::vector<Attribute> attributes;
  };
  void write_dataset(const std::string& path, const std::vector<float>& values, int width);
  void write_xdmf() const;
  std::string group_name(std::int64_t step) const;

  std::string directory_, name_;
  hid_t file_ = -1;
  hid_t group_ = -1;
  std::vector<Snapshot> snapshots_;
  bool open_ = false;
};

}  // namespace lbmlsm
