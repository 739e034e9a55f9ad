# Tests of lbmlsm::fluid against the paper's theory (Sec. II A, II C): label "fluid".
# One source per line, sorted by name (a new test is one inserted line at its own place).
set(fluid_test_sources
  shell_test_support.cpp
  test_boundary_force.cpp
  test_classification_scan.cpp
  test_collision.cpp
  test_couette.cpp
  test_fluid_guards.cpp
  test_fluid_moments.cpp
  test_fluid_step_snapshot.cpp
  test_incremental_geometry.cpp
  test_kernels.cpp
  test_mapping_paths.cpp
  test_moving_capsule.cpp
  test_node_conversion.cpp
  test_relaxation.cpp
  test_scene_box.cpp
  test_shell_balance.cpp
  test_shell_classification.cpp
  test_shell_coupling_performance.cpp
  test_shell_mapping.cpp
  test_shell_neighbour_lists.cpp
  test_waves.cpp
)
# The fluid process's scene rules (box, initial state, guard), compiled in from app/: the
# process is an executable, not a library. One per line, sorted.
set(fluid_app_sources
  ${PROJECT_SOURCE_DIR}/fluid_solver/app/fluid_process.cpp
  ${PROJECT_SOURCE_DIR}/fluid_solver/app/fluid_step_snapshot.cpp
  ${PROJECT_SOURCE_DIR}/fluid_solver/app/scene_box.cpp
)
lbmlsm_add_gtest(fluid_tests
  SOURCES ${fluid_test_sources} ${fluid_app_sources}
  LIBS lbmlsm::fluid
  LABELS fluid)
target_include_directories(fluid_tests PRIVATE ${PROJECT_SOURCE_DIR}/fluid_solver/app)
