cmake_minimum_required(VERSION 3.20)
project(grasp_tool VERSION 0.1.0 LANGUAGES CXX)

# Non-boolean settings are cache strings, booleans are options.
option(GRASP_TOOL_BUILD_TESTS "Build the C++ tests (needs GoogleTest and CGAL)" OFF)
option(GRASP_TOOL_BUILD_BENCH "Build the benchmarks (needs libqhull_r and CGAL)" OFF)
option(GRASP_TOOL_BUILD_PYTHON "Build the pybind11 extension grasp_tool._core" OFF)
option(GRASP_TOOL_NATIVE "Compile with -march=native (faster, not portable)" OFF)

# The C++ package (libraries, headers, CMake config, mesh reader; docs/cpp.md). Off inside the
# Python wheel, which gets only _core and the reader.
if(DEFINED SKBUILD)
  set(_gt_install_default OFF)
else()
  set(_gt_install_default ON)
endif()
option(GRASP_TOOL_INSTALL "Install the C++ libraries, headers and CMake package"
       ${_gt_install_default})
if(GRASP_TOOL_BUILD_PYTHON AND BUILD_SHARED_LIBS)
  message(FATAL_ERROR "GRASP_TOOL_BUILD_PYTHON links the library into the module statically: "
                      "configure it without BUILD_SHARED_LIBS=ON")
endif()

if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR AND NOT CMAKE_BUILD_TYPE
   AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(assimp REQUIRED)
include(GNUInstallDirs)
include(GenerateExportHeader)
include(CMakePackageConfigHelpers)

# Generated public headers (the export macros) live here, installed with the others.
set(GRASP_TOOL_GENERATED_INCLUDE "${CMAKE_CURRENT_BINARY_DIR}/include")

# Flags for our own targets only, never passed on to users: warnings and -march=native.
function(grasp_tool_own_flags target)
  target_compile_options(${target} PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
  if(GRASP_TOOL_NATIVE)
    target_compile_options(${target} PRIVATE -march=native)
  endif()
endfunction()

# A library of ours: C++17 and the public headers for users, only the API exported from a
# shared build (hidden visibility + the export macro of `export_header`, which
# generate_export_header writes empty for a static build).
function(grasp_tool_library target export_name macro export_header)
  set_target_properties(${target} PROPERTIES
    EXPORT_NAME ${export_name}
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    POSITION_INDEPENDENT_CODE ON
    VERSION ${PROJECT_VERSION}
    SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
  target_compile_features(${target} PUBLIC cxx_std_17)
  target_include_directories(${target} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/cpp/include>
    $<BUILD_INTERFACE:${GRASP_TOOL_GENERATED_INCLUDE}>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  string(REGEX REPLACE "_API$" "" _base "${macro}")
  generate_export_header(${target} BASE_NAME ${_base} EXPORT_MACRO_NAME ${macro}
    EXPORT_FILE_NAME "${GRASP_TOOL_GENERATED_INCLUDE}/grasp_tool/${export_header}")
  grasp_tool_own_flags(${target})
endfunction()

# grasp_tool::core: hull, wrench space, quality, Jacobians, meshes without files (validation,
# mass properties, sampling, built-ins), search. Eigen and OpenMP only.
add_library(grasp_tool_core
  cpp/src/hull.cpp
  cpp/src/hull_linalg.hpp
  cpp/src/hull_quickhull.hpp
  cpp/src/hull_workspace.hpp
  cpp/src/wrench_space.cpp
  cpp/src/quality.cpp
  cpp/src/jacobians.cpp
  cpp/src/mesh.cpp
  cpp/src/mesh_validate.cpp
  cpp/src/mass_properties.cpp
  cpp/src/sampling.cpp
  cpp/src/builtin_objects.cpp
  cpp/src/search.cpp
  cpp/src/knn_grid.cpp
  cpp/src/search_paper.cpp
  cpp/src/search_default.cpp
  cpp/src/surface_index.cpp
  cpp/src/assignment.cpp
  cpp/src/facet_weights.cpp
  cpp/src/facet_weights.hpp
  cpp/src/assist.cpp
  cpp/src/contact_regions.cpp
  cpp/src/search_directions.cpp
  cpp/src/search_pairs.cpp
  cpp/src/search_local.cpp
  cpp/src/search_certificate.cpp
  cpp/src/search_precision.cpp
  cpp/src/refine.cpp
)
add_library(grasp_tool::core ALIAS grasp_tool_core)
grasp_tool_library(grasp_tool_core core GRASP_TOOL_API export.hpp)
target_link_libraries(grasp_tool_core PUBLIC Eigen3::Eigen OpenMP::OpenMP_CXX)

# What reads a file with assimp, compiled once for the mesh library and the reader executable.
add_library(grasp_tool_mesh_scene OBJECT
  cpp/src/mesh_scene.cpp
  cpp/src/mesh_scene.hpp
  cpp/src/mesh_reply.cpp
  cpp/src/mesh_reply.hpp
)
set_target_properties(grasp_tool_mesh_scene PROPERTIES
  POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
# Core's headers without linking core: the reader needs none of its code.
target_include_directories(grasp_tool_mesh_scene PUBLIC
  $<TARGET_PROPERTY:grasp_tool_core,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_features(grasp_tool_mesh_scene PUBLIC cxx_std_17)
target_link_libraries(grasp_tool_mesh_scene PUBLIC Eigen3::Eigen assimp::assimp)
grasp_tool_own_flags(grasp_tool_mesh_scene)

# The isolated reader (docs/cpp.md): load_mesh starts it with posix_spawn.
add_executable(grasp_tool_mesh_reader cpp/src/mesh_reader_main.cpp)
add_executable(grasp_tool::mesh_reader ALIAS grasp_tool_mesh_reader)
set_target_properties(grasp_tool_mesh_reader PROPERTIES EXPORT_NAME mesh_reader)
target_link_libraries(grasp_tool_mesh_reader PRIVATE grasp_tool_mesh_scene)
grasp_tool_own_flags(grasp_tool_mesh_reader)

# grasp_tool::mesh: load_mesh (mesh_io.hpp); assimp stays private.
add_library(grasp_tool_mesh cpp/src/mesh_io.cpp cpp/src/mesh_size_check.cpp
  $<TARGET_OBJECTS:grasp_tool_mesh_scene>)
add_library(grasp_tool::mesh ALIAS grasp_tool_mesh)
grasp_tool_library(grasp_tool_mesh mesh GRASP_TOOL_MESH_API mesh_export.hpp)
target_link_libraries(grasp_tool_mesh PUBLIC grasp_tool_core PRIVATE assimp::assimp ${CMAKE_DL_LIBS})
set_target_properties(grasp_tool_mesh PROPERTIES INSTALL_RPATH "$ORIGIN")
add_dependencies(grasp_tool_mesh grasp_tool_mesh_reader)
# Where mesh_reader_path() looks (after the folder of the binary holding the library).
file(RELATIVE_PATH _gt_libexec_from_lib "${CMAKE_INSTALL_FULL_LIBDIR}"
     "${CMAKE_INSTALL_FULL_LIBEXECDIR}")
target_compile_definitions(grasp_tool_mesh PRIVATE
  GRASP_TOOL_MESH_READER_NAME="$<TARGET_FILE_NAME:grasp_tool_mesh_reader>"
  GRASP_TOOL_MESH_READER_FROM_LIBDIR="${_gt_libexec_from_lib}"
  GRASP_TOOL_MESH_READER_INSTALLED="${CMAKE_INSTALL_FULL_LIBEXECDIR}/$<TARGET_FILE_NAME:grasp_tool_mesh_reader>"
  GRASP_TOOL_MESH_READER_BUILD="$<TARGET_FILE:grasp_tool_mesh_reader>")

# grasp_tool::grasp_tool: both, for existing users (tests, bench, the Python module).
add_library(grasp_tool INTERFACE)
add_library(grasp_tool::grasp_tool ALIAS grasp_tool)
target_link_libraries(grasp_tool INTERFACE grasp_tool_core grasp_tool_mesh)

if(GRASP_TOOL_INSTALL)
  set(_gt_cmake_dir "${CMAKE_INSTALL_LIBDIR}/cmake/grasp_tool")
  install(TARGETS grasp_tool_core EXPORT grasp_toolCoreTargets)
  install(TARGETS grasp_tool_mesh grasp_tool EXPORT grasp_toolMeshTargets)
  install(TARGETS grasp_tool_mesh_reader EXPORT grasp_toolMeshTargets
          RUNTIME DESTINATION "${CMAKE_INSTALL_LIBEXECDIR}")
  # Public headers only: cpp/include/grasp_tool and the generated export macros.
  install(DIRECTORY cpp/include/grasp_tool DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}"
          FILES_MATCHING PATTERN "*.hpp")
  install(FILES "${GRASP_TOOL_GENERATED_INCLUDE}/grasp_tool/export.hpp"
                "${GRASP_TOOL_GENERATED_INCLUDE}/grasp_tool/mesh_export.hpp"
          DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/grasp_tool")
  install(EXPORT grasp_toolCoreTargets NAMESPACE grasp_tool:: DESTINATION "${_gt_cmake_dir}")
  install(EXPORT grasp_toolMeshTargets NAMESPACE grasp_tool:: DESTINATION "${_gt_cmake_dir}")
  configure_package_config_file(cmake/grasp_toolConfig.cmake.in
    "${CMAKE_CURRENT_BINARY_DIR}/grasp_toolConfig.cmake" INSTALL_DESTINATION "${_gt_cmake_dir}")
  write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/grasp_toolConfigVersion.cmake"
    COMPATIBILITY SameMinorVersion)
  install(FILES "${CMAKE_CURRENT_BINARY_DIR}/grasp_toolConfig.cmake"
                "${CMAKE_CURRENT_BINARY_DIR}/grasp_toolConfigVersion.cmake"
          DESTINATION "${_gt_cmake_dir}")
endif()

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
    bindings/assist.cpp
    bindings/contact_regions.cpp
    bindings/refine.cpp
  )
  target_link_libraries(_core PRIVATE grasp_tool)
  target_compile_definitions(_core PRIVATE GRASP_TOOL_VERSION="${PROJECT_VERSION}")
  if(GRASP_TOOL_NATIVE)
    target_compile_options(_core PRIVATE -march=native)
  endif()
  # The reader next to _core: mesh_reader_path() looks beside the binary holding the library.
  install(TARGETS _core grasp_tool_mesh_reader DESTINATION grasp_tool)
endif()

if(GRASP_TOOL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests/cpp)
  add_subdirectory(tests/package)
endif()

if(GRASP_TOOL_BUILD_BENCH)
  add_subdirectory(bench)
endif()
