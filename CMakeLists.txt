cmake_minimum_required(VERSION 3.25)
project(tetragel VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(TETRAGEL_WERROR "Treat warnings as errors" OFF)
option(TETRAGEL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(TETRAGEL_NATIVE "Optimise for the build machine (-march=native)" ON)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

add_compile_options(-Wall -Wextra -Wpedantic)
if(TETRAGEL_WERROR)
  add_compile_options(-Werror)
endif()
if(TETRAGEL_NATIVE AND NOT TETRAGEL_SANITIZE)
  add_compile_options(-march=native)
endif()
if(TETRAGEL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  # GCC 12's flow analysis under the sanitizers' instrumentation reports std::regex and
  # std::function internals as "maybe uninitialized" (false positives in libstdc++ headers);
  # the Release build keeps the warning as an error.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(SQLite3 REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
# MPI execution of campaigns (tetragel run --mpi); the C API only, no MPI-2 C++ bindings.
set(MPI_CXX_SKIP_MPICXX ON)
find_package(MPI REQUIRED COMPONENTS CXX)

# The version string recorded in every result file and job hash.
set(TETRAGEL_VERSION ${PROJECT_VERSION})
execute_process(COMMAND git describe --always --dirty --abbrev=12
                WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE TETRAGEL_GIT OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
configure_file(solver/version.h.in ${CMAKE_BINARY_DIR}/generated/solver/version.h @ONLY)

enable_testing()

add_subdirectory(solver)
add_subdirectory(orchestrator)
add_subdirectory(bench)
add_subdirectory(tests)
