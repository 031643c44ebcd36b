# The orchestrator's overhead benchmark (issue 4): jobs per second through submit -> claim ->
# solver process -> result check -> done, and status/query latency on a 10,000-job store.
# Enabled by add_subdirectory(orch) in bench/CMakeLists.txt.
add_executable(tetragel-orch-bench orch_overhead.cpp)
target_link_libraries(tetragel-orch-bench PRIVATE tetragel_orchestrator CLI11::CLI11)
target_compile_definitions(tetragel-orch-bench PRIVATE TETRAGEL_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
