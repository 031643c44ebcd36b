include(GoogleTest)

# One executable per test file; the folder gives the tier (a ctest label):
#   unit/          laws and small units against closed forms (fast; run under ASan+UBSan too)
#   verification/  physics scenes against analytic results and LIGGGHTS
#   integration/   real processes, real SQLite and HDF5 files
# The longest suites (seconds on this 2-core machine, clean-clone ctest -j2). ctest starts tests
# with a higher COST first; a clean clone has no cost data of earlier runs and would start these
# last, leaving one core idle while they finish.
set(TETRAGEL_TEST_COST_calibration_test 380)
set(TETRAGEL_TEST_COST_diagnosis_proof_test 320)
set(TETRAGEL_TEST_COST_diagnose_cli_test 240)
set(TETRAGEL_TEST_COST_diagnose_phases_quasi_static_test 180)
set(TETRAGEL_TEST_COST_mechanism_signature_test 280)
# Suites whose SetUpTestSuite runs the solver (a bead realisation and its synthetic recordings):
# one ctest test for the whole executable, so that the fixture is made once, not once per test
# (gtest_discover_tests runs every test in a process of its own). A failure names its test in the
# output.
set(TETRAGEL_TEST_WHOLE_calibration_test ON)
set(TETRAGEL_TEST_WHOLE_diagnose_cli_test ON)
# Its tests share the prepared beads (one per diameter ratio, ~5-8 s each) within one process.
set(TETRAGEL_TEST_WHOLE_mechanism_signature_test ON)

function(tetragel_add_tests tier)
  file(GLOB files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${tier}/*_test.cpp)
  foreach(file ${files})
    get_filename_component(name ${file} NAME_WE)
    add_executable(${name} ${file})
    target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
    target_compile_definitions(${name} PRIVATE
      TETRAGEL_SOURCE_DIR="${CMAKE_SOURCE_DIR}" TETRAGEL_BINARY_DIR="${CMAKE_BINARY_DIR}")
    set(cost 0)
    if(DEFINED TETRAGEL_TEST_COST_${name})
      set(cost ${TETRAGEL_TEST_COST_${name}})
    endif()
    if(TETRAGEL_TEST_WHOLE_${name})
      add_test(NAME ${name} COMMAND ${name})
      set_tests_properties(${name} PROPERTIES LABELS ${tier} COST ${cost})
    else()
      gtest_discover_tests(${name} PROPERTIES LABELS ${tier} COST ${cost} DISCOVERY_TIMEOUT 60)
    endif()
  endforeach()
endfunction()

set(TETRAGEL_TEST_LIBS tetragel_solver)
if(TARGET tetragel_orchestrator)
  list(APPEND TETRAGEL_TEST_LIBS tetragel_orchestrator)
endif()
tetragel_add_tests(unit ${TETRAGEL_TEST_LIBS})
tetragel_add_tests(verification ${TETRAGEL_TEST_LIBS})
tetragel_add_tests(integration ${TETRAGEL_TEST_LIBS})

# Peer checks against LIGGGHTS 3.8.0 (label verification): run real liggghts and tetragel-solver.
add_subdirectory(peer)
# Fuzzing the recording parsers: the replay always, libFuzzer when clang can (fuzz/CMakeLists.txt).
add_subdirectory(fuzz)
