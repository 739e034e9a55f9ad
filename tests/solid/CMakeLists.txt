# lbmlsm::solid tests (lattice spring model, paper Sec. II B / III A). Run: ctest -L solid
lbmlsm_add_gtest(solid_tests
  SOURCES
    test_elastic_constants.cpp
    test_wave_speed.cpp
    test_verlet_energy.cpp
    test_forces.cpp
    test_shell_lattice.cpp
    test_stability.cpp
    test_breathing.cpp
    test_kernels.cpp
    test_equivalent_strain.cpp
    test_solid_guards.cpp
    test_surface_correction.cpp
    test_wall.cpp
    test_solid_step_snapshot.cpp
    # The implicit-coupling snapshot of the solid process, compiled in from app/.
    ${PROJECT_SOURCE_DIR}/solid_solver/app/solid_step_snapshot.cpp
  LIBS lbmlsm::solid
  LABELS solid)
target_include_directories(solid_tests PRIVATE ${PROJECT_SOURCE_DIR}/solid_solver/app)
