# One step of the package test (tests/package/CMakeLists.txt), run as cmake -P with MODE:
#   install       cmake --install BUILD_DIR into a fresh PREFIX; exactly the public headers
#                 (cpp/include/grasp_tool + the generated export macros), the CMake package
#                 files, the libraries and the reader
#   installed     the example against PREFIX alone (its grasp_toolConfig.cmake must be the one
#                 found); run on the built-in and on OBJ through the prefix's reader
#   core          the example linking only grasp_tool::core, with assimp undiscoverable and
#                 every assimp header replaced by an #error; and every core public header
#                 compiled alone the same way
#   subdirectory  the example built with grasp_tool through add_subdirectory
cmake_minimum_required(VERSION 3.20)
string(REPLACE "|" ";" ASSIMP_INCLUDE_DIRS "${ASSIMP_INCLUDE_DIRS}")
string(REPLACE "|" ";" EIGEN_INCLUDE_DIRS "${EIGEN_INCLUDE_DIRS}")

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE out)
  if(NOT rc EQUAL 0)
    string(REPLACE ";" " " cmd "${ARGN}")
    message(FATAL_ERROR "failed (${rc}): ${cmd}\n${out}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()

function(expect_in text part what)
  string(FIND "${text}" "${part}" at)
  if(at LESS 0)
    message(FATAL_ERROR "${what}: expected '${part}' in:\n${text}")
  endif()
endfunction()

# Configures (with nothing but `prefix_path` to find packages in), builds, and leaves the
# example's path in `exe`.
function(build_example source build prefix_path)
  set(launcher)
  if(LAUNCHER)
    set(launcher -DCMAKE_CXX_COMPILER_LAUNCHER=${LAUNCHER})
  endif()
  run(${CMAKE_COMMAND} -E env --unset=CMAKE_PREFIX_PATH --unset=grasp_tool_DIR
      --unset=GRASP_TOOL_MESH_READER
      ${CMAKE_COMMAND} -S ${source} -B ${build} -G ${GENERATOR}
      -DCMAKE_MAKE_PROGRAM=${MAKE_PROGRAM} -DCMAKE_CXX_COMPILER=${CXX} ${launcher}
      -DCMAKE_BUILD_TYPE=${BUILD_TYPE} -DBUILD_SHARED_LIBS=${SHARED}
      -DCMAKE_PREFIX_PATH=${prefix_path} -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF
      -DCMAKE_FIND_USE_SYSTEM_PACKAGE_REGISTRY=OFF ${ARGN})
  run(${CMAKE_COMMAND} --build ${build})
  file(GLOB_RECURSE found LIST_DIRECTORIES false "${build}/teleop_consumer")
  list(FILTER found EXCLUDE REGEX "CMakeFiles")
  if(NOT found)
    message(FATAL_ERROR "no teleop_consumer executable under ${build}")
  endif()
  list(GET found 0 e)
  set(exe "${e}" PARENT_SCOPE)
endfunction()

# The example's grasp_tool must come from PREFIX.
function(expect_found_in_prefix build)
  file(STRINGS "${build}/CMakeCache.txt" dir REGEX "^grasp_tool_DIR:")
  string(REGEX REPLACE "^[^=]*=" "" dir "${dir}")
  file(REAL_PATH "${PREFIX}" real_prefix)
  file(REAL_PATH "${dir}" real_dir)
  string(FIND "${real_dir}/" "${real_prefix}/" at)
  if(NOT at EQUAL 0)
    message(FATAL_ERROR "grasp_tool was found in '${dir}', not in the prefix ${PREFIX}")
  endif()
endfunction()

function(run_example exe)
  run(${CMAKE_COMMAND} -E env --unset=GRASP_TOOL_MESH_READER ${exe} ${ARGN})
  expect_in("${run_output}" "force closure, epsilon" "teleop_consumer ${ARGN}")
  message(STATUS "teleop_consumer ${ARGN}:\n${run_output}")
  set(run_output "${run_output}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE "${WORK_DIR}")
file(MAKE_DIRECTORY "${WORK_DIR}")

if(MODE STREQUAL "install")
  file(REMOVE_RECURSE "${PREFIX}")
  run(${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${PREFIX})
  file(GLOB_RECURSE got RELATIVE "${PREFIX}/include" "${PREFIX}/include/*")
  file(GLOB want RELATIVE "${SOURCE_DIR}/cpp/include" "${SOURCE_DIR}/cpp/include/grasp_tool/*.hpp")
  list(APPEND want grasp_tool/export.hpp grasp_tool/mesh_export.hpp)
  list(SORT got)
  list(SORT want)
  if(NOT got STREQUAL want)
    message(FATAL_ERROR "installed headers differ from the public ones:\n  got  ${got}\n  want ${want}")
  endif()
  file(GLOB private RELATIVE "${SOURCE_DIR}/cpp/src" "${SOURCE_DIR}/cpp/src/*")
  file(GLOB_RECURSE all RELATIVE "${PREFIX}" "${PREFIX}/*")
  foreach(f IN LISTS all)
    get_filename_component(name "${f}" NAME)
    if(name IN_LIST private)
      message(FATAL_ERROR "the install tree holds a private source: ${f}")
    endif()
  endforeach()
  foreach(f grasp_toolConfig.cmake grasp_toolConfigVersion.cmake grasp_toolCoreTargets.cmake
            grasp_toolMeshTargets.cmake)
    file(GLOB_RECURSE hit "${PREFIX}/*/cmake/grasp_tool/${f}")
    if(NOT hit)
      message(FATAL_ERROR "missing from the install tree: cmake/grasp_tool/${f}")
    endif()
  endforeach()
  if(NOT EXISTS "${PREFIX}/libexec/grasp_tool_mesh_reader")
    message(FATAL_ERROR "missing from the install tree: libexec/grasp_tool_mesh_reader")
  endif()
  message(STATUS "installed: ${all}")

elseif(MODE STREQUAL "installed")
  build_example("${SOURCE_DIR}/examples/teleop_consumer" "${WORK_DIR}/build" "${PREFIX}")
  expect_found_in_prefix("${WORK_DIR}/build")
  run_example(${exe})
  run_example(${exe} --mesh ${OBJ})
  expect_in("${run_output}" "mesh reader: ${PREFIX}/libexec/grasp_tool_mesh_reader" "reader")
  if(SHARED)  # a shared library finds the reader of its own prefix
    run_example(${exe} --mesh ${OBJ} --auto-reader)
    expect_in("${run_output}" "mesh reader: ${PREFIX}/libexec/grasp_tool_mesh_reader"
              "reader found by the library")
  endif()

elseif(MODE STREQUAL "core")
  # Every assimp header shadowed by one that fails to compile.
  set(poison "${WORK_DIR}/poison")
  foreach(dir IN LISTS ASSIMP_INCLUDE_DIRS)
    file(GLOB_RECURSE headers RELATIVE "${dir}" "${dir}/assimp/*")
    foreach(h IN LISTS headers)
      file(WRITE "${poison}/${h}" "#error \"assimp header ${h} reached from grasp_tool::core\"\n")
    endforeach()
  endforeach()
  file(WRITE "${WORK_DIR}/probe.cpp" "#include <assimp/scene.h>\nint main() {}\n")
  execute_process(COMMAND ${CXX} -fsyntax-only -I${poison} ${WORK_DIR}/probe.cpp
                  RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
  if(rc EQUAL 0)
    message(FATAL_ERROR "the poisoned assimp headers in ${poison} do not stop a compile")
  endif()
  # Each core public header on its own (all but the mesh target's).
  file(GLOB headers RELATIVE "${PREFIX}/include" "${PREFIX}/include/grasp_tool/*.hpp")
  list(REMOVE_ITEM headers grasp_tool/mesh_io.hpp grasp_tool/mesh_export.hpp)
  set(eigen)
  foreach(dir IN LISTS EIGEN_INCLUDE_DIRS)
    list(APPEND eigen -isystem ${dir})
  endforeach()
  foreach(h IN LISTS headers)
    file(WRITE "${WORK_DIR}/header.cpp" "#include <${h}>\n")
    run(${CXX} -std=c++17 -fopenmp -fsyntax-only -I${poison} -I${PREFIX}/include ${eigen}
        ${WORK_DIR}/header.cpp)
  endforeach()
  build_example("${SOURCE_DIR}/examples/teleop_consumer" "${WORK_DIR}/build" "${PREFIX}"
                -DTELEOP_CONSUMER_MESH=OFF -DCMAKE_DISABLE_FIND_PACKAGE_assimp=ON
                -DCMAKE_CXX_FLAGS=-I${poison})
  expect_found_in_prefix("${WORK_DIR}/build")
  run_example(${exe})

elseif(MODE STREQUAL "subdirectory")
  build_example("${SOURCE_DIR}/tests/package/subdirectory" "${WORK_DIR}/build" ""
                -DGRASP_TOOL_SOURCE_DIR=${SOURCE_DIR})
  run_example(${exe})
  run_example(${exe} --mesh ${OBJ})
  expect_in("${run_output}" "mesh reader: ${WORK_DIR}/build/grasp_tool/grasp_tool_mesh_reader"
            "reader of the subdirectory build")

else()
  message(FATAL_ERROR "unknown MODE '${MODE}'")
endif()
