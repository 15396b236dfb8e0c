// libFuzzer target for convex_hull (docs/reliability.md, "Hull fuzzing"; run by fuzz/run.sh).
//
// The fuzz bytes choose a point set in 2..8 dimensions (hull_fuzz_input.hpp: random, lattice,
// cospherical, lower-dimensional, grids, duplicates, points on a cube's faces; jittered by
// 1e-12..1e-6, scaled to 1e-8 or 1e8, translated far from the origin) and the options; the hull
// is built and every output checked (hull_fuzz_checks.hpp). A failed check prints what failed
// and aborts, which libFuzzer reports as a crash and saves the input. With HULL_FUZZ_DUMP=file
// set, the decoded points are also written there as text (tests/data/hull/README.md), which is
// how a found case becomes a regression test.
#include "hull_fuzz_checks.hpp"
#include "hull_fuzz_input.hpp"

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const hull_fuzz::Case c = hull_fuzz::decode(data, size);
  if (const char* dump = std::getenv("HULL_FUZZ_DUMP")) hull_fuzz::write_points(dump, c);
  grasp_tool::HullResult h;
  try {
    grasp_tool::convex_hull(c.points, c.options, hull_fuzz::workspace(), h);
  } catch (const std::invalid_argument& e) {
    hull_fuzz::fail(c, std::string("invalid_argument on valid input: ") + e.what());
  } catch (const std::runtime_error& e) {
    // Allowed by the contract (never a silently wrong hull): a clear error for input too
    // close to degenerate. The message must say so.
    if (std::string(e.what()).rfind("convex_hull:", 0) != 0) hull_fuzz::fail(c, e.what());
    return 0;
  }
  hull_fuzz::check_hull(c, h);
  return 0;
}
