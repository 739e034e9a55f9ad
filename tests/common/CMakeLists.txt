lbmlsm_add_gtest(test_common
  SOURCES test_scene.cpp test_channel.cpp test_curve_auth.cpp test_output_files.cpp test_wire_checks.cpp test_shared_segment.cpp
  LIBS lbmlsm::coupling HDF5::HDF5
  LABELS common)
target_compile_definitions(test_common PRIVATE LBMLSM_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/scenarios")
