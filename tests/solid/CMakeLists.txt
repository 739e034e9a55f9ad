# lbmlsm::solid tests (lattice spring model, paper Sec. II B / III A). Run: ctest -L solid
# One test source per line, sorted by name: a new test is one inserted line at its own place, so
# branches that add tests merge without conflicts.
set(solid_test_sources
  test_breathing.cpp
  test_elastic_constants.cpp
  test_equivalent_strain.cpp
  test_forces.cpp
  test_kernels.cpp
  test_shell_lattice.cpp
  test_solid_guards.cpp
  test_solid_step_snapshot.cpp
  test_step_outputs.cpp
  test_stability.cpp
  test_surface_correction.cpp
  test_verlet_energy.cpp
  test_wall.cpp
  test_wave_speed.cpp
)
# Sources of the solid process compiled in from app/ (the process is an executable, not a
# library), one per line, sorted: the implicit-coupling snapshot.
set(solid_app_sources
  ${PROJECT_SOURCE_DIR}/solid_solver/app/solid_step_snapshot.cpp
)
lbmlsm_add_gtest(solid_tests
  SOURCES ${solid_test_sources} ${solid_app_sources}
  LIBS lbmlsm::solid
  LABELS solid)
target_include_directories(solid_tests PRIVATE ${PROJECT_SOURCE_DIR}/solid_solver/app)
