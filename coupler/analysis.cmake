# lbmlsm::analysis — analytic breathing-mode frequencies (Buxton et al. 2005, Appendix B) and the
# damped-mode frequency estimator. Included from coupler/CMakeLists.txt.
add_library(lbmlsm_analysis
  ${CMAKE_CURRENT_LIST_DIR}/src/analysis/spherical_bessel.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/analysis/root_finding.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/analysis/breathing_mode_equations.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/analysis/breathing_modes.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/analysis/frequency_estimator.cpp
  ${CMAKE_CURRENT_LIST_DIR}/src/analysis/frequency_table.cpp
)
add_library(lbmlsm::analysis ALIAS lbmlsm_analysis)
target_include_directories(lbmlsm_analysis PUBLIC ${CMAKE_CURRENT_LIST_DIR}/include)
target_link_libraries(lbmlsm_analysis PUBLIC Eigen3::Eigen lbmlsm::coupling)

# breathing_table: the analytic curves of Fig. 6 as CSV (bin/ of the build tree).
add_executable(breathing_table ${CMAKE_CURRENT_LIST_DIR}/src/analysis/breathing_table.cpp)
target_link_libraries(breathing_table PRIVATE lbmlsm::analysis)
