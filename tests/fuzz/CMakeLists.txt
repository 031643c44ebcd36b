# Fuzzing the recording parsers (CSV, curve CSV, manifest and sidecar JSON). Two drivers call
# the one entry point in recordings_fuzz_target.h:
#
# recordings_fuzz_replay (any compiler): runs the parsers over a deterministic, seeded corpus of
#   mutated inputs. Test `recordings_fuzz_replay` (label "fuzz"), always.
# recordings_fuzz (clang only): a libFuzzer target with ASan and UBSan, defined in
#   libfuzzer/CMakeLists.txt. Test `recordings_fuzz` runs it for 30 s from the replay's seeds
#   (fixture `recordings_fuzz_corpus` writes them). How it gets built:
#   * the build uses clang: libfuzzer/ is a subdirectory of this build;
#   * the build uses another compiler (CI: g++): an ExternalProject configures libfuzzer/ as a
#     small project of its own with clang++ in build/tests/fuzz/libfuzzer and builds it as part
#     of `all` (BUILD_ALWAYS: a no-op rebuild takes a second, and an edit of a parser is never
#     missed). Only when clang++ exists and can link -fsanitize=fuzzer,address,undefined
#     (libFuzzer and the sanitizer runtimes: Debian's libclang-rt-14-dev), which configure
#     probes once; otherwise it says so and the suite runs the replay alone.
#   Set TETRAGEL_FUZZ_CLANGXX to choose the compiler, or to OFF to skip the libFuzzer target.
#   Run it longer by hand:
#     build/tests/fuzz/recordings_fuzz_replay --write-corpus /tmp/corpus
#     build/tests/fuzz/libfuzzer/recordings_fuzz -max_total_time=600 /tmp/corpus
add_executable(recordings_fuzz_replay recordings_fuzz_replay.cpp)
target_link_libraries(recordings_fuzz_replay PRIVATE tetragel_orchestrator)
target_include_directories(recordings_fuzz_replay PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_features(recordings_fuzz_replay PRIVATE cxx_std_20)
add_test(NAME recordings_fuzz_replay COMMAND recordings_fuzz_replay 20000 1)
set_tests_properties(recordings_fuzz_replay PROPERTIES LABELS fuzz TIMEOUT 300)

set(fuzz_binary "")
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_subdirectory(libfuzzer)
  set(fuzz_binary $<TARGET_FILE:recordings_fuzz>)
else()
  find_program(TETRAGEL_FUZZ_CLANGXX NAMES clang++ clang++-16 clang++-15 clang++-14
               DOC "clang++ for the libFuzzer target (OFF: none)")
  if(TETRAGEL_FUZZ_CLANGXX AND NOT DEFINED TETRAGEL_FUZZ_CLANG_WORKS)
    # Can it compile and link a fuzzer with the sanitizers? (Missing runtimes fail at link.)
    set(probe_dir ${CMAKE_CURRENT_BINARY_DIR}/probe)
    file(WRITE ${probe_dir}/probe.cpp
         "#include <cstddef>\n#include <cstdint>\nextern \"C\" int LLVMFuzzerTestOneInput("
         "const std::uint8_t*, std::size_t) { return 0; }\n")
    execute_process(COMMAND ${TETRAGEL_FUZZ_CLANGXX} -fsanitize=fuzzer,address,undefined
                            probe.cpp -o probe
                    WORKING_DIRECTORY ${probe_dir} RESULT_VARIABLE probe_status
                    OUTPUT_QUIET ERROR_VARIABLE probe_error)
    if(probe_status EQUAL 0)
      set(TETRAGEL_FUZZ_CLANG_WORKS ON CACHE INTERNAL "clang++ links libFuzzer targets")
    else()
      set(TETRAGEL_FUZZ_CLANG_WORKS OFF CACHE INTERNAL "clang++ links libFuzzer targets")
      message(STATUS "libFuzzer: ${TETRAGEL_FUZZ_CLANGXX} cannot link -fsanitize=fuzzer "
                     "(install libclang-rt-14-dev): ${probe_error}")
    endif()
  endif()
  if(TETRAGEL_FUZZ_CLANGXX AND TETRAGEL_FUZZ_CLANG_WORKS)
    include(ExternalProject)
    ExternalProject_Add(recordings_fuzz_clang
      SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}/libfuzzer
      BINARY_DIR ${CMAKE_CURRENT_BINARY_DIR}/libfuzzer
      CMAKE_ARGS -DCMAKE_CXX_COMPILER=${TETRAGEL_FUZZ_CLANGXX}
                 -DCMAKE_BUILD_TYPE=RelWithDebInfo
                 -DTETRAGEL_SOURCE_DIR=${CMAKE_SOURCE_DIR}
                 -DTETRAGEL_GENERATED_DIR=${CMAKE_BINARY_DIR}/generated
                 -DTETRAGEL_WERROR=${TETRAGEL_WERROR}
      BUILD_ALWAYS ON
      INSTALL_COMMAND ""
      BUILD_BYPRODUCTS ${CMAKE_CURRENT_BINARY_DIR}/libfuzzer/recordings_fuzz)
    set(fuzz_binary ${CMAKE_CURRENT_BINARY_DIR}/libfuzzer/recordings_fuzz)
    message(STATUS "libFuzzer: recordings_fuzz built with ${TETRAGEL_FUZZ_CLANGXX}")
  else()
    message(STATUS "libFuzzer: no usable clang++; the suite runs recordings_fuzz_replay only")
  endif()
endif()

if(fuzz_binary)
  set(corpus ${CMAKE_CURRENT_BINARY_DIR}/corpus)
  # A fresh corpus each run (libFuzzer adds what it finds to it), so that runs are alike.
  add_test(NAME recordings_fuzz_corpus
           COMMAND sh -c "rm -rf '${corpus}' && '$<TARGET_FILE:recordings_fuzz_replay>' --write-corpus '${corpus}'")
  # -max_total_time=30: the suite's brief run; -seed=1: the same mutation sequence each run.
  # Any crash, sanitizer report or broken promise (recordings_fuzz_target.h aborts) fails it.
  add_test(NAME recordings_fuzz
           COMMAND ${fuzz_binary} -max_total_time=30 -seed=1 -rss_limit_mb=2048 ${corpus})
  set_tests_properties(recordings_fuzz_corpus PROPERTIES LABELS fuzz FIXTURES_SETUP fuzz_corpus)
  set_tests_properties(recordings_fuzz PROPERTIES LABELS fuzz FIXTURES_REQUIRED fuzz_corpus
                       TIMEOUT 120)
endif()
