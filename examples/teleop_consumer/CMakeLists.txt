# A C++ program using an installed grasp_tool: cmake -S . -B build -DCMAKE_PREFIX_PATH=<prefix>
# (docs/cpp.md). Also works next to grasp_tool through add_subdirectory.
cmake_minimum_required(VERSION 3.20)
project(teleop_consumer LANGUAGES CXX)

option(TELEOP_CONSUMER_MESH "Read mesh files too (links grasp_tool::mesh, needs assimp)" ON)

if(NOT TARGET grasp_tool::core)  # not already there through add_subdirectory
  if(TELEOP_CONSUMER_MESH)
    find_package(grasp_tool 0.1 CONFIG REQUIRED)
  else()
    find_package(grasp_tool 0.1 CONFIG REQUIRED COMPONENTS core)
  endif()
endif()

add_executable(teleop_consumer main.cpp)
if(TELEOP_CONSUMER_MESH)
  target_link_libraries(teleop_consumer PRIVATE grasp_tool::mesh)
  target_compile_definitions(teleop_consumer PRIVATE TELEOP_CONSUMER_MESH
    TELEOP_CONSUMER_MESH_READER="$<TARGET_FILE:grasp_tool::mesh_reader>")
else()
  target_link_libraries(teleop_consumer PRIVATE grasp_tool::core)
endif()
