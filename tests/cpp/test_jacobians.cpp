#include <gtest/gtest.h>
// placeholder: tests land with the issue that builds jacobians
TEST(Placeholder, jacobians) { SUCCEED(); }
