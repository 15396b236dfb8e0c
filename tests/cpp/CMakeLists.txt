find_package(GTest REQUIRED)

# The test meshes ship with the repository (tests/data, see tests/data/ycb/README.md).
set(GRASP_TOOL_TEST_DATA_DIR "${PROJECT_SOURCE_DIR}/tests/data" CACHE PATH
    "Folder of the test and benchmark meshes")

# One test executable per source topic (tests mirror the sources).
function(grasp_tool_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE grasp_tool GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    GRASP_TOOL_TEST_DATA_DIR="${GRASP_TOOL_TEST_DATA_DIR}")
  add_test(NAME ${name} COMMAND ${name})
endfunction()

# Hull (issue 2). The CGAL comparison lives in its own translation unit: CGAL compiles slowly.
grasp_tool_add_test(test_hull test_hull.cpp)
# Inputs that once broke the hull (tests/data/hull) and the longer near-degenerate sweep (issue 18)
grasp_tool_add_test(test_hull_regressions test_hull_regressions.cpp)
option(GRASP_TOOL_TEST_CGAL "Also the CGAL comparison test (slow to compile)" ON)
if(GRASP_TOOL_TEST_CGAL)
  find_package(CGAL REQUIRED)
  grasp_tool_add_test(test_hull_cgal test_hull_cgal.cpp)
  target_link_libraries(test_hull_cgal PRIVATE CGAL::CGAL)
endif()

# Grasp analysis (issue 3)
grasp_tool_add_test(test_wrench_space test_wrench_space.cpp)
grasp_tool_add_test(test_quality test_quality.cpp)
grasp_tool_add_test(test_expanding_polytope test_expanding_polytope.cpp)
grasp_tool_add_test(test_jacobians test_jacobians.cpp)

# Objects (issue 4)
grasp_tool_add_test(test_mesh test_mesh.cpp)
grasp_tool_add_test(test_sampling test_sampling.cpp)
grasp_tool_add_test(test_builtin_objects test_builtin_objects.cpp)

# The isolated mesh reader (issue 13)
grasp_tool_add_test(test_mesh_reader test_mesh_reader.cpp)
set_tests_properties(test_mesh_reader PROPERTIES TIMEOUT 300)
# Declared sizes of mesh files and the bounded counts (issue 18)
grasp_tool_add_test(test_mesh_size_check test_mesh_size_check.cpp)

# Search (issue 5)
grasp_tool_add_test(test_search test_search.cpp)
# Precision seeding (issue 17)
grasp_tool_add_test(test_search_precision test_search_precision.cpp)

# Surface refinement of the search's best grasps (issue 17)
grasp_tool_add_test(test_refine test_refine.cpp)

# Live assistance (issue 12)
grasp_tool_add_test(test_assist test_assist.cpp)
# The hot-path entries with the malloc-seeing counter (issue 18)
grasp_tool_add_test(test_allocations test_allocations.cpp)
# Sessions in several threads (issue 18: run under ThreadSanitizer by scripts/sanitize.sh)
grasp_tool_add_test(test_assist_threads test_assist_threads.cpp)
# Contact regions (issue 20)
grasp_tool_add_test(test_contact_regions test_contact_regions.cpp)
# Search internals (issue 17) and the evaluation hints: the private headers of cpp/src, one test per file. They call
# private functions, which a shared library does not export (hidden visibility): the static
# build runs them.
if(NOT BUILD_SHARED_LIBS)
  foreach(t test_search_directions test_search_pairs test_search_local test_search_certificate test_knn_grid test_quality_hints)
    grasp_tool_add_test(${t} ${t}.cpp)
    target_include_directories(${t} PRIVATE ${PROJECT_SOURCE_DIR}/cpp/src)
  endforeach()
endif()
