#include <gtest/gtest.h>
// placeholder: tests land with the issue that builds mesh
TEST(Placeholder, mesh) { SUCCEED(); }
