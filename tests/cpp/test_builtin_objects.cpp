#include <gtest/gtest.h>
// placeholder: tests land with the issue that builds builtin_objects
TEST(Placeholder, builtin_objects) { SUCCEED(); }
