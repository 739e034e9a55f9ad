# The coupler's run reports (label: coupler). The report is compiled in from coupler/app: the
# coupler is an executable, not a library.
if(TARGET lbmlsm_analysis)
  lbmlsm_add_gtest(coupler_tests
    SOURCES
      test_breathing_report.cpp
      ${PROJECT_SOURCE_DIR}/coupler/app/breathing_report.cpp
    LIBS lbmlsm::coupling lbmlsm::analysis
    LABELS coupler)
  target_include_directories(coupler_tests PRIVATE ${PROJECT_SOURCE_DIR}/coupler/app)
endif()

# The accelerations of implicit coupling (Aitken, IQN-ILS) on fixed-point problems with known
# answers (label: coupler).
lbmlsm_add_gtest(acceleration_tests
  SOURCES test_acceleration.cpp
  LIBS lbmlsm::acceleration
  LABELS coupler)
