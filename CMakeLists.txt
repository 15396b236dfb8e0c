cmake_minimum_required(VERSION 3.20)
project(grasp_tool VERSION 0.1.0 LANGUAGES CXX)

# Non-boolean settings are cache strings, booleans are options.
option(GRASP_TOOL_BUILD_TESTS "Build the C++ tests (needs GoogleTest and CGAL)" OFF)
option(GRASP_TOOL_BUILD_BENCH "Build the benchmarks (needs libqhull_r and CGAL)" OFF)
option(GRASP_TOOL_BUILD_PYTHON "Build the pybind11 extension grasp_tool._core" OFF)
option(GRASP_TOOL_NATIVE "Compile with -march=native (faster, not portable)" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(assimp REQUIRED)
include(GNUInstallDirs)

# The library: sources written out, one concept per file.
add_library(grasp_tool STATIC
  cpp/src/hull.cpp
  cpp/src/hull_linalg.hpp
  cpp/src/hull_quickhull.hpp
  cpp/src/hull_workspace.hpp
  cpp/src/wrench_space.cpp
  cpp/src/quality.cpp
  cpp/src/jacobians.cpp
  cpp/src/mesh.cpp
  cpp/src/mesh_io.cpp
  cpp/src/mesh_validate.cpp
  cpp/src/mass_properties.cpp
  cpp/src/sampling.cpp
  cpp/src/builtin_objects.cpp
  cpp/src/search.cpp
  cpp/src/knn_grid.cpp
  cpp/src/search_paper.cpp
  cpp/src/search_default.cpp
  cpp/src/search_directions.cpp
  cpp/src/search_pairs.cpp
  cpp/src/search_local.cpp
  cpp/src/search_certificate.cpp
)
add_library(grasp_tool::grasp_tool ALIAS grasp_tool)
target_include_directories(grasp_tool PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(grasp_tool PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX PRIVATE assimp::assimp)
target_compile_options(grasp_tool PRIVATE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
if(GRASP_TOOL_NATIVE)
  target_compile_options(grasp_tool PUBLIC -march=native)
endif()
set_target_properties(grasp_tool PROPERTIES VERSION ${PROJECT_VERSION})

if(GRASP_TOOL_BUILD_PYTHON)
  find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
  pybind11_add_module(_core MODULE
    bindings/module.cpp
    bindings/hull.cpp
    bindings/wrench_space.cpp
    bindings/jacobians.cpp
    bindings/mesh.cpp
    bindings/search.cpp
  )
  target_link_libraries(_core PRIVATE grasp_tool)
  target_compile_definitions(_core PRIVATE GRASP_TOOL_VERSION="${PROJECT_VERSION}")
  install(TARGETS _core DESTINATION grasp_tool)
endif()

if(GRASP_TOOL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
endif()

if(GRASP_TOOL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
