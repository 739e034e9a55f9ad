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
  LIBS lbmlsm::solid
  LABELS solid)
