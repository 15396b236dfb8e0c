// placeholder until the QuickHull lands
#include "grasp_tool/hull.hpp"
namespace grasp_tool {
struct HullWorkspace::Impl {};
HullWorkspace::HullWorkspace() : impl_(new Impl) {}
HullWorkspace::~HullWorkspace() = default;
HullWorkspace::HullWorkspace(HullWorkspace&&) noexcept = default;
HullWorkspace& HullWorkspace::operator=(HullWorkspace&&) noexcept = default;
}  // namespace grasp_tool
