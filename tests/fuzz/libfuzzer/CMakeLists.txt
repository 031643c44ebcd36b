# The libFuzzer target recordings_fuzz, clang only. Used two ways (tests/fuzz/CMakeLists.txt):
#   * as a subdirectory, when the whole build uses clang;
#   * as a project of its own, built with clang by an ExternalProject from a g++ build, given
#     TETRAGEL_SOURCE_DIR, TETRAGEL_GENERATED_DIR (the main build's generated headers) and
#     TETRAGEL_WERROR.
# The parsers it exercises are compiled into it with libFuzzer's coverage instrumentation (the
# orchestrator library is not instrumented), plus ASan and UBSan.
cmake_minimum_required(VERSION 3.20)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(tetragel_recordings_fuzz LANGUAGES CXX)
  find_package(nlohmann_json 3 REQUIRED)
  # The sources are written for g++ and silence some of its warnings by name
  # (#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"), a group clang does not know.
  add_compile_options(-Wall -Wextra -Wpedantic -Wno-unknown-warning-option)
  if(TETRAGEL_WERROR)
    add_compile_options(-Werror)
  endif()
else()
  set(TETRAGEL_SOURCE_DIR ${CMAKE_SOURCE_DIR})
  set(TETRAGEL_GENERATED_DIR ${CMAKE_BINARY_DIR}/generated)
endif()

file(GLOB json_sources CONFIGURE_DEPENDS ${TETRAGEL_SOURCE_DIR}/solver/json/*.cpp)
add_executable(recordings_fuzz
  ${CMAKE_CURRENT_SOURCE_DIR}/../recordings_fuzz.cpp
  ${TETRAGEL_SOURCE_DIR}/orchestrator/recordings/csv.cpp
  ${TETRAGEL_SOURCE_DIR}/orchestrator/recordings/metadata.cpp
  ${TETRAGEL_SOURCE_DIR}/orchestrator/recordings/recording.cpp
  ${json_sources})
target_include_directories(recordings_fuzz PRIVATE ${TETRAGEL_SOURCE_DIR} ${TETRAGEL_GENERATED_DIR})
target_compile_definitions(recordings_fuzz PRIVATE
                           TETRAGEL_SCHEMA_DIR="${TETRAGEL_SOURCE_DIR}/schemas")
target_link_libraries(recordings_fuzz PRIVATE nlohmann_json::nlohmann_json)
target_compile_features(recordings_fuzz PRIVATE cxx_std_20)
target_compile_options(recordings_fuzz PRIVATE -fsanitize=fuzzer,address,undefined
                       -fno-sanitize-recover=undefined -fno-omit-frame-pointer -g -O1)
target_link_options(recordings_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
