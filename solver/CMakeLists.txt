# JSON helpers shared by solver and orchestrator (schema validation, canonical form).
file(GLOB TETRAGEL_JSON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/json/*.cpp)
add_library(tetragel_json STATIC ${TETRAGEL_JSON_SOURCES})
target_include_directories(tetragel_json PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated)
target_link_libraries(tetragel_json PUBLIC nlohmann_json::nlohmann_json)

# The physics library: everything under solver/ except the executable's main.
file(GLOB_RECURSE TETRAGEL_SOLVER_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/state/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/contact/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/neighbor/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/integrate/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/walls/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/bead/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/protocol/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/io/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/engine/*.cpp)
add_library(tetragel_solver STATIC ${TETRAGEL_SOLVER_SOURCES})
target_include_directories(tetragel_solver PUBLIC ${CMAKE_SOURCE_DIR} ${CMAKE_BINARY_DIR}/generated
                           ${HDF5_INCLUDE_DIRS})
target_compile_definitions(tetragel_solver PUBLIC
                           TETRAGEL_SCHEMA_DIR="${CMAKE_SOURCE_DIR}/schemas")
target_link_libraries(tetragel_solver PUBLIC tetragel_json spdlog::spdlog ${HDF5_C_LIBRARIES})
# The pair loop's threads (OpenMP), and its vectorised block: sqrt must not set errno for the
# compiler to vectorise the laws (they never take the root of a negative number).
find_package(OpenMP REQUIRED COMPONENTS CXX)
target_link_libraries(tetragel_solver PRIVATE OpenMP::OpenMP_CXX)
set_source_files_properties(engine/forces.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)

add_executable(tetragel-solver app/main.cpp)
target_link_libraries(tetragel-solver PRIVATE tetragel_solver CLI11::CLI11)

# Schemas are compiled into the binaries so that an installed solver validates without the tree.
file(READ ${CMAKE_SOURCE_DIR}/schemas/scene.schema.json TETRAGEL_SCENE_SCHEMA)
file(READ ${CMAKE_SOURCE_DIR}/schemas/run.schema.json TETRAGEL_RUN_SCHEMA)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/io/embedded_schemas.h.in
               ${CMAKE_BINARY_DIR}/generated/solver/io/embedded_schemas.h @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/schemas/scene.schema.json
             ${CMAKE_SOURCE_DIR}/schemas/run.schema.json)
