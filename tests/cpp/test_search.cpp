#include <gtest/gtest.h>
// placeholder: tests land with the issue that builds search
TEST(Placeholder, search) { SUCCEED(); }
