#include <gtest/gtest.h>
// placeholder: tests land with the issue that builds sampling
TEST(Placeholder, sampling) { SUCCEED(); }
