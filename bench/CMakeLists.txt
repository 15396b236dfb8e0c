# Benchmarks: our hull against libqhull_r and CGAL (references only; not linked by users).
find_package(Qhull REQUIRED)
find_package(CGAL REQUIRED)

# Hull (issue 2). CGAL lives alone in reference_cgal.cpp: it compiles slowly, and its flags
# (-frounding-math) stay out of the other files. qhull's C headers stay in reference_qhull.cpp.
add_library(bench_reference_cgal OBJECT reference_cgal.cpp)
target_link_libraries(bench_reference_cgal PRIVATE CGAL::CGAL grasp_tool)
add_executable(bench_hull bench_hull.cpp reference_qhull.cpp)
target_link_libraries(bench_hull PRIVATE grasp_tool Qhull::qhull_r bench_reference_cgal)
string(TOUPPER "${CMAKE_BUILD_TYPE}" _bench_build_type)
string(STRIP "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_bench_build_type}}" _bench_flags)
if(GRASP_TOOL_NATIVE)
  string(APPEND _bench_flags " -march=native")
endif()
set(_bench_build "${CMAKE_BUILD_TYPE}, ${_bench_flags}")
target_compile_definitions(bench_hull PRIVATE
  GRASP_TOOL_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
  "GRASP_BENCH_BUILD_FLAGS=\"${_bench_build}\"")
foreach(_t bench_hull bench_reference_cgal)
  target_compile_options(${_t} PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
endforeach()

# Not a timed test: it fails only when a hull disagrees with qhull (so the benchmark cannot rot).
if(GRASP_TOOL_BUILD_TESTS)
  add_test(NAME bench_hull_smoke COMMAND bench_hull --quick --check)
endif()

# Live assistance (issue 12): per-frame latency of AssistSession::update().
add_executable(bench_assist bench_assist.cpp)
target_link_libraries(bench_assist PRIVATE grasp_tool)
target_compile_definitions(bench_assist PRIVATE GRASP_TOOL_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
target_compile_options(bench_assist PRIVATE $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra>)
