if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/bench_main.cpp)
  add_executable(tetragel-bench bench_main.cpp)
  target_link_libraries(tetragel-bench PRIVATE tetragel_solver CLI11::CLI11 Eigen3::Eigen)
  target_compile_definitions(tetragel-bench PRIVATE TETRAGEL_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()
add_subdirectory(orch)
# A measurement program of the Biot pore fluid's drainage on a prepared bead (docs/mechanisms.md §2).
add_executable(tetragel-drain-probe drain_probe.cpp)
target_link_libraries(tetragel-drain-probe PRIVATE tetragel_solver CLI11::CLI11)
