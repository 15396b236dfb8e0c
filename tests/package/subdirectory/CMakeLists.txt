# The example built next to grasp_tool's sources through add_subdirectory (tests/package).
cmake_minimum_required(VERSION 3.20)
project(grasp_tool_subdirectory_consumer LANGUAGES CXX)
add_subdirectory("${GRASP_TOOL_SOURCE_DIR}" grasp_tool)
add_subdirectory("${GRASP_TOOL_SOURCE_DIR}/examples/teleop_consumer" teleop_consumer)
