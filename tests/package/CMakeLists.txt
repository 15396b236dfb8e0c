# The C++ package as a user sees it (docs/cpp.md): install this build tree into a fresh
# prefix and check it holds only public headers, then configure, build and run
# examples/teleop_consumer against that prefix alone, again linking only grasp_tool::core
# where assimp cannot be found or included, and once more through add_subdirectory.
set(_pkg_work "${CMAKE_CURRENT_BINARY_DIR}")
set(_pkg_prefix "${_pkg_work}/prefix")
get_target_property(_pkg_assimp_inc assimp::assimp INTERFACE_INCLUDE_DIRECTORIES)
get_target_property(_pkg_eigen_inc Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
# Lists cross to the script with | for ;.
string(REPLACE ";" "|" _pkg_assimp_inc "${_pkg_assimp_inc}")
string(REPLACE ";" "|" _pkg_eigen_inc "${_pkg_eigen_inc}")
if(BUILD_SHARED_LIBS)
  set(_pkg_shared ON)
else()
  set(_pkg_shared OFF)
endif()
set(_pkg_args
  -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
  -DBUILD_DIR=${PROJECT_BINARY_DIR}
  -DPREFIX=${_pkg_prefix}
  -DGENERATOR=${CMAKE_GENERATOR}
  -DMAKE_PROGRAM=${CMAKE_MAKE_PROGRAM}
  -DCXX=${CMAKE_CXX_COMPILER}
  -DLAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}
  -DBUILD_TYPE=${CMAKE_BUILD_TYPE}
  -DSHARED=${_pkg_shared}
  -DASSIMP_INCLUDE_DIRS=${_pkg_assimp_inc}
  -DEIGEN_INCLUDE_DIRS=${_pkg_eigen_inc}
  -DOBJ=${GRASP_TOOL_TEST_DATA_DIR}/ycb/044_flat_screwdriver.obj)
set(_pkg_script "${CMAKE_CURRENT_SOURCE_DIR}/package_test.cmake")

add_test(NAME package_install
         COMMAND ${CMAKE_COMMAND} ${_pkg_args} -DMODE=install -DWORK_DIR=${_pkg_work}/install
                 -P ${_pkg_script})
set_tests_properties(package_install PROPERTIES FIXTURES_SETUP grasp_tool_prefix)
foreach(_mode installed core subdirectory)
  add_test(NAME package_consumer_${_mode}
           COMMAND ${CMAKE_COMMAND} ${_pkg_args} -DMODE=${_mode}
                   -DWORK_DIR=${_pkg_work}/consumer_${_mode} -P ${_pkg_script})
  set_tests_properties(package_consumer_${_mode} PROPERTIES TIMEOUT 1200)
endforeach()
set_tests_properties(package_consumer_installed package_consumer_core PROPERTIES
                     FIXTURES_REQUIRED grasp_tool_prefix)
