find_package(GTest REQUIRED)

# One test executable per source topic (tests mirror the sources).
function(grasp_tool_add_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE grasp_tool GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    GRASP_TOOL_SHARED_DIR="${CMAKE_SOURCE_DIR}/../shared")
  add_test(NAME ${name} COMMAND ${name})
endfunction()

grasp_tool_add_test(test_hull test_hull.cpp)
