#include <gtest/gtest.h>
// placeholder: tests land with the issue that builds quality
TEST(Placeholder, quality) { SUCCEED(); }
