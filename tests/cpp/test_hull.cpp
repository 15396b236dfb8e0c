#include <gtest/gtest.h>
#include "grasp_tool/hull.hpp"
TEST(Hull, Placeholder) { SUCCEED(); }
