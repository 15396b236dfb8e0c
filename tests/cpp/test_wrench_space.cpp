#include <gtest/gtest.h>
// placeholder: tests land with the issue that builds wrench_space
TEST(Placeholder, wrench_space) { SUCCEED(); }
