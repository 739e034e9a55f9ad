# lbmlsm::analysis tests (label: analysis).
lbmlsm_add_gtest(analysis_tests
  SOURCES
    test_spherical_bessel.cpp
    test_vacuo_modes.cpp
    test_filled_modes.cpp
    test_frequency_table.cpp
    test_frequency_estimator.cpp
  LIBS lbmlsm::analysis
  LABELS analysis)
