# Tests of lbmlsm::fluid against the paper's theory (Sec. II A, II C): label "fluid".
lbmlsm_add_gtest(fluid_tests
  SOURCES
    test_boundary_force.cpp
    test_collision.cpp
    test_fluid_guards.cpp
    test_couette.cpp
    test_kernels.cpp
    test_node_conversion.cpp
    test_relaxation.cpp
    test_shell_coupling.cpp
    test_waves.cpp
  LIBS lbmlsm::fluid
  LABELS fluid)
