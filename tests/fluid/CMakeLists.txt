# Tests of lbmlsm::fluid against the paper's theory (Sec. II A, II C): label "fluid".
lbmlsm_add_gtest(fluid_tests
  SOURCES
    test_boundary_force.cpp
    test_classification_scan.cpp
    test_collision.cpp
    test_fluid_guards.cpp
    test_fluid_moments.cpp
    test_couette.cpp
    test_kernels.cpp
    test_moving_capsule.cpp
    test_node_conversion.cpp
    test_relaxation.cpp
    test_scene_box.cpp
    test_shell_coupling.cpp
    test_waves.cpp
    test_fluid_step_snapshot.cpp
    # The fluid process's scene rules (box, initial state, guard), compiled in from app/: the
    # process is an executable, not a library.
    ${PROJECT_SOURCE_DIR}/fluid_solver/app/fluid_process.cpp
    ${PROJECT_SOURCE_DIR}/fluid_solver/app/fluid_step_snapshot.cpp
    ${PROJECT_SOURCE_DIR}/fluid_solver/app/scene_box.cpp
  LIBS lbmlsm::fluid
  LABELS fluid)
target_include_directories(fluid_tests PRIVATE ${PROJECT_SOURCE_DIR}/fluid_solver/app)
