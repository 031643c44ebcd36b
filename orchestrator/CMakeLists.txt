# The orchestrator library: campaigns, store, execution, statistics, recordings.
file(GLOB_RECURSE TETRAGEL_ORCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER TETRAGEL_ORCH_SOURCES EXCLUDE REGEX ".*/app/.*")
# The MPI backend in a library of its own: only the tetragel command links MPI.
set(TETRAGEL_ORCH_MPI_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/exec/mpi_executor.cpp)
list(REMOVE_ITEM TETRAGEL_ORCH_SOURCES ${TETRAGEL_ORCH_MPI_SOURCES})
if(TETRAGEL_ORCH_SOURCES)
  add_library(tetragel_orchestrator STATIC ${TETRAGEL_ORCH_SOURCES})
  target_include_directories(tetragel_orchestrator PUBLIC ${CMAKE_SOURCE_DIR}
                             ${CMAKE_BINARY_DIR}/generated ${HDF5_INCLUDE_DIRS})
  target_link_libraries(tetragel_orchestrator PUBLIC tetragel_json spdlog::spdlog SQLite::SQLite3
                        ${HDF5_C_LIBRARIES} Threads::Threads)
  target_compile_definitions(tetragel_orchestrator PUBLIC
                             TETRAGEL_SCHEMA_DIR="${CMAKE_SOURCE_DIR}/schemas")
  # calibrate/: Eigen, Boost.Math (header-only) and NLopt.
  find_package(Boost 1.74 REQUIRED)
  find_package(NLopt REQUIRED)
  target_link_libraries(tetragel_orchestrator PUBLIC Eigen3::Eigen Boost::headers NLopt::nlopt)
  add_library(tetragel_orchestrator_mpi STATIC ${TETRAGEL_ORCH_MPI_SOURCES})
  target_link_libraries(tetragel_orchestrator_mpi PUBLIC tetragel_orchestrator PRIVATE MPI::MPI_CXX)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/app/main.cpp)
  file(GLOB TETRAGEL_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/app/*.cpp)
  add_executable(tetragel ${TETRAGEL_APP_SOURCES})
  target_link_libraries(tetragel PRIVATE tetragel_orchestrator tetragel_orchestrator_mpi
                        CLI11::CLI11)
endif()
