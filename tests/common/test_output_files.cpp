// Output helpers: the HDF5 time series reads back exactly (also after a flush with the writer
// still open, as when a run dies later); summary JSON is well formed.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "lbmlsm/common/json_object.hpp"
#include "lbmlsm/common/time_series_file.hpp"

using namespace lbmlsm;

namespace {
std::vector<double> read_doubles(const std::string& path, const std::string& dataset) {
  // Same locking flags as the writer: HDF5 refuses to open one file twice in a process with
  // different flags (other processes may use the default; see the launcher test).
  hid_t access = H5Pcreate(H5P_FILE_ACCESS);
  H5Pset_file_locking(access, false, true);
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, access);
  H5Pclose(access);
  EXPECT_GE(file, 0);
  hid_t d = H5Dopen2(file, dataset.c_str(), H5P_DEFAULT);
  hid_t space = H5Dget_space(d);
  hssize_t n = H5Sget_simple_extent_npoints(space);
  std::vector<double> v(static_cast<std::size_t>(n));
  H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Sclose(space);
  H5Dclose(d);
  H5Fclose(file);
  return v;
}
}  // namespace

TEST(TimeSeriesFile, RowsReadBackExactlyAfterFlush) {
  const std::string path = "/tmp/lbmlsm-test-series-" + std::to_string(::getpid()) + ".h5";
  {
    TimeSeriesFile file(path, "observables");
    int step = file.add_column("step", 1, "1", "step", true);
    int value = file.add_column("value", 1, "dx", "a value");
    int vec = file.add_column("vec", 3, "dx/dt", "a vector");
    for (int i = 0; i < 2500; ++i) {
      file.set(step, i);
      file.set(value, std::sin(0.1 * i));
      const double v[3] = {1.0 * i, 2.0 * i, 3.0 * i};
      file.set(vec, v);
      file.commit_row();
    }
    file.flush();
    // Read while the writer is still open: what a crash after this point leaves behind.
    auto values = read_doubles(path, "/observables/value");
    ASSERT_EQ(values.size(), 2500u);
    for (int i = 0; i < 2500; ++i) EXPECT_EQ(values[i], std::sin(0.1 * i));
    auto steps = read_doubles(path, "/observables/step");
    EXPECT_EQ(steps[2499], 2499.0);
    auto vecs = read_doubles(path, "/observables/vec");
    ASSERT_EQ(vecs.size(), 7500u);
    EXPECT_EQ(vecs[3 * 100 + 2], 300.0);
  }
  std::remove(path.c_str());
}

TEST(JsonObject, NestedObjectsAndEscapes) {
  JsonObject inner;
  inner.set("a", 1.5).set_bool("ok", true);
  JsonObject o;
  o.set("name", "say \"hi\"\n").set("inner", inner).set("list", std::vector<double>{1, NAN});
  o.set("objects", std::vector<JsonObject>{inner, inner});
  const std::string text = o.dump();
  EXPECT_NE(text.find("\"say \\\"hi\\\"\\n\""), std::string::npos) << text;
  EXPECT_NE(text.find("[1, null]"), std::string::npos) << text;
  // Balanced braces and brackets.
  int braces = 0, brackets = 0;
  for (char c : text) {
    braces += (c == '{') - (c == '}');
    brackets += (c == '[') - (c == ']');
  }
  EXPECT_EQ(braces, 0);
  EXPECT_EQ(brackets, 0);
}
