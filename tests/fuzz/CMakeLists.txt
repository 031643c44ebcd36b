# Fuzzing the recording parsers (CSV, curve CSV, manifest and sidecar JSON).
#
# recordings_fuzz_replay: any compiler. Runs the parsers over a deterministic, seeded corpus
#   of mutated inputs; part of the test suite (label "fuzz").
# recordings_fuzz: clang only, a libFuzzer target. The parsers it exercises are compiled into
#   it with coverage instrumentation (the orchestrator library itself is not), plus ASan and
#   UBSan. The suite runs it briefly from the replay's seed corpus; run it longer by hand:
#     build/tests/fuzz/recordings_fuzz -max_total_time=600 build/tests/fuzz/corpus
set(TETRAGEL_FUZZ_PARSER_SOURCES
    ${CMAKE_SOURCE_DIR}/orchestrator/recordings/csv.cpp
    ${CMAKE_SOURCE_DIR}/orchestrator/recordings/metadata.cpp
    ${CMAKE_SOURCE_DIR}/orchestrator/recordings/recording.cpp)
file(GLOB TETRAGEL_FUZZ_JSON_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/solver/json/*.cpp)

add_executable(recordings_fuzz_replay recordings_fuzz_replay.cpp)
target_link_libraries(recordings_fuzz_replay PRIVATE tetragel_orchestrator)
target_include_directories(recordings_fuzz_replay PRIVATE ${CMAKE_SOURCE_DIR})
target_compile_features(recordings_fuzz_replay PRIVATE cxx_std_20)
add_test(NAME recordings_fuzz_replay COMMAND recordings_fuzz_replay 20000 1)
set_tests_properties(recordings_fuzz_replay PROPERTIES LABELS fuzz TIMEOUT 300)

if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_executable(recordings_fuzz recordings_fuzz.cpp ${TETRAGEL_FUZZ_PARSER_SOURCES}
                 ${TETRAGEL_FUZZ_JSON_SOURCES})
  target_include_directories(recordings_fuzz PRIVATE ${CMAKE_SOURCE_DIR}
                             ${CMAKE_BINARY_DIR}/generated)
  target_compile_definitions(recordings_fuzz PRIVATE
                             TETRAGEL_SCHEMA_DIR="${CMAKE_SOURCE_DIR}/schemas")
  if(TARGET nlohmann_json::nlohmann_json)
    target_link_libraries(recordings_fuzz PRIVATE nlohmann_json::nlohmann_json)
  endif()
  target_compile_features(recordings_fuzz PRIVATE cxx_std_20)
  target_compile_options(recordings_fuzz PRIVATE -fsanitize=fuzzer,address,undefined
                         -fno-omit-frame-pointer)
  target_link_options(recordings_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  set(TETRAGEL_FUZZ_CORPUS ${CMAKE_CURRENT_BINARY_DIR}/corpus)
  add_test(NAME recordings_fuzz_corpus
           COMMAND recordings_fuzz_replay --write-corpus ${TETRAGEL_FUZZ_CORPUS})
  add_test(NAME recordings_fuzz
           COMMAND recordings_fuzz -max_total_time=30 -seed=1 -rss_limit_mb=2048
                   ${TETRAGEL_FUZZ_CORPUS})
  set_tests_properties(recordings_fuzz_corpus PROPERTIES LABELS fuzz FIXTURES_SETUP fuzz_corpus)
  set_tests_properties(recordings_fuzz PROPERTIES LABELS fuzz FIXTURES_REQUIRED fuzz_corpus
                       TIMEOUT 120)
endif()
