// Live-assistance latency (issue 12): AssistSession::update() per frame for 3, 4 and 5
// fingers, including the projection onto the mesh, the assignment and the suggestions, on
// the built-in screwdriver and the YCB Phillips screwdriver scan. Frames are fingertips
// walked 0-3 cm along the surface from an optimal grasp (search.hpp), random normal forces
// 0.3-1.5 N; every frame is timed alone (wall clock and the thread's CPU time). Reference
// in the same run: one evaluate_contacts() of the same contacts (a frame costs about
// 2 + fingers such evaluations, see docs/assist.md).
//
//   build/cpp/bench/bench_assist [--frames N] [--write docs/benchmarks.md]
//   build/cpp/bench/bench_assist --sequence [--targets FILE]   (one pass over each row's 200
//     frames, a line per frame; bench/assist_instructions.py runs it under callgrind for the
//     instructions per frame; FILE caches the searched targets between runs; --aggregate:
//     no per-frame dumps, for one profile of all frames)
//   --fingers N: only the rows with N fingers
#include "bench_common.hpp"

#include <grasp_tool/assist.hpp>
#include <grasp_tool/builtin_objects.hpp>
#include <grasp_tool/mesh_io.hpp>
#include <grasp_tool/search.hpp>

#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#else
#define CALLGRIND_ZERO_STATS
#define CALLGRIND_DUMP_STATS
#endif

#include <chrono>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>

using namespace grasp_tool;

namespace {

double wall_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

double cpu_now() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size()))) - 1);
  return v[k];
}

std::string load_average() {
  std::ifstream in("/proc/loadavg");
  double a = 0, b = 0, c = 0;
  in >> a >> b >> c;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.1f, %.1f, %.1f", a, b, c);
  return buf;
}

Eigen::Matrix3Xd optimal(const GraspObject& obj, int n) {
  WrenchSpaceOptions wo;
  wo.torque_scale = obj.radius;
  const GraspProblem gp(obj.samples.points, obj.samples.normals, 0.5, wo);
  SearchOptions so;
  so.seed = 1;
  so.threads = 1;
  so.max_evaluations = 4000;
  const SearchResult r = optimize_grasp(SearchProblem(gp, n, GraspType::Power), so);
  if (!r.found) throw std::runtime_error("no force-closure grasp found for the benchmark target");
  Eigen::Matrix3Xd p(3, n);
  for (int i = 0; i < n; ++i) p.col(i) = obj.samples.points.col(r.best.indices[static_cast<std::size_t>(i)]);
  return p;
}

Eigen::Vector3d walk(const SurfaceIndex& index, Eigen::Vector3d p, double length, std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  SurfacePoint sp = index.nearest(p);
  Eigen::Vector3d t(g(rng), g(rng), g(rng));
  for (double done = 0; done < length; done += 5e-4) {
    t -= t.dot(sp.normal) * sp.normal;
    t.normalize();
    sp = index.nearest(sp.point + 5e-4 * t);
  }
  return sp.point;
}

struct Row {
  std::string object;
  int fingers = 0;
  int faces = 0;
  double fc = 0;  // fraction of frames force closure (measured)
  double wall_med = 0, wall_p99 = 0, wall_max = 0, cpu_med = 0, cpu_p99 = 0, eval_med = 0, eval_p99 = 0;
};

/// One frame alone: under callgrind its costs are zeroed before and dumped after (one dump
/// per frame; no-ops outside valgrind, and without valgrind's header).
/// With --aggregate no dumps: one profile of every frame (callgrind_annotate, perf).
bool g_dump_frames = true;

const AssistFrame& sequence_update(AssistSession& s, const Eigen::Matrix3Xd& p, const Eigen::MatrixXd& F) {
  if (!g_dump_frames) return s.update(p, F);
  CALLGRIND_ZERO_STATS;
  const AssistFrame& f = s.update(p, F);
  CALLGRIND_DUMP_STATS;
  return f;
}

/// --sequence: after the warm-up pass, one pass over the distinct frames through
/// sequence_update(), a line per frame (row, frame, contacts, force closure measured and
/// placement, checked directions, CPU us) on stdout.
void sequence(const std::string& name, AssistSession& s, const std::vector<Eigen::Matrix3Xd>& pts,
              const std::vector<Eigen::MatrixXd>& frc, int n) {
  for (std::size_t k = 0; k < pts.size(); ++k) {
    const double c0 = cpu_now();
    const AssistFrame& f = sequence_update(s, pts[k], frc[k]);
    const double c1 = cpu_now();
    int directions = 0;
    for (const FingerSuggestion& sg : f.suggestions) directions += !sg.direction.isZero();
    double gains = 0.0;  // checked gains summed (a fingerprint of the suggestions)
    for (const FingerSuggestion& sg : f.suggestions) gains += sg.checked_gain;
    std::printf("%s\t%d\t%zu\t%d\t%d\t%d\t%d\t%.1f\t%.17g\t%.17g\t%.17g\n", name.c_str(), n, k, f.contacts,
                int(f.force_closure), int(f.placement_force_closure), directions, 1e6 * (c1 - c0), f.quality,
                f.placement_quality, gains);
  }
}

/// The optimal grasp of `obj` with n contacts; with `cache` (--targets FILE) read from that
/// file when it holds one for (name, n), else searched and appended (so a run under valgrind
/// need not repeat the searches).
Eigen::Matrix3Xd target_for(const std::string& name, const GraspObject& obj, int n, const std::string& cache) {
  if (!cache.empty()) {
    std::ifstream in(cache);
    std::string key;
    int count = 0;
    while (in >> std::quoted(key) >> count) {
      Eigen::Matrix3Xd p(3, count);
      for (int i = 0; i < 3 * count; ++i) in >> p.data()[i];
      if (key == name && count == n) return p;
    }
  }
  const Eigen::Matrix3Xd p = optimal(obj, n);
  if (!cache.empty()) {
    std::ofstream out(cache, std::ios::app);
    out << std::quoted(name) << ' ' << n << std::setprecision(17);
    for (int i = 0; i < 3 * n; ++i) out << ' ' << p.data()[i];
    out << '\n';
  }
  return p;
}

Row measure(const std::string& name, const GraspObject& obj, int n, int frames, bool trace = false,
            const std::string& cache = "") {
  const Eigen::Matrix3Xd target = target_for(name, obj, n, cache);
  AssistSession s(obj.mesh, target);
  std::mt19937_64 rng(42 + n);
  std::uniform_real_distribution<double> len(0.0, 0.03), force(0.3, 1.5);
  const int distinct = 200;
  std::vector<Eigen::Matrix3Xd> pts;
  std::vector<Eigen::MatrixXd> frc;
  for (int k = 0; k < distinct; ++k) {
    Eigen::Matrix3Xd p(3, n);
    Eigen::MatrixXd F(1, n);
    for (int i = 0; i < n; ++i) {
      p.col(i) = walk(s.surface(), target.col(i), len(rng), rng);
      F(0, i) = force(rng);
    }
    pts.push_back(p);
    frc.push_back(F);
  }
  for (int k = 0; k < distinct; ++k) s.update(pts[static_cast<std::size_t>(k)], frc[static_cast<std::size_t>(k)]);  // warm-up
  if (trace) {
    sequence(name, s, pts, frc, n);
    return Row{};
  }
  std::vector<double> wall, cpu, eval;
  wall.reserve(static_cast<std::size_t>(frames));
  cpu.reserve(static_cast<std::size_t>(frames));
  int fc = 0;
  Contacts c;
  c.mu = Eigen::VectorXd::Constant(1, 0.5);
  GraspWorkspace ws;
  ContactQuality cq;
  for (int k = 0; k < frames; ++k) {
    const std::size_t j = static_cast<std::size_t>(k % distinct);
    const double w0 = wall_now(), c0 = cpu_now();
    const AssistFrame& f = s.update(pts[j], frc[j]);
    const double c1 = cpu_now(), w1 = wall_now();
    wall.push_back(w1 - w0);
    cpu.push_back(c1 - c0);
    fc += f.force_closure;
    if (k < distinct) {  // the reference: one evaluation of the frame's contacts
      c.positions = f.points;
      c.normals = f.normals;
      evaluate_contacts(c, s.wrench_options(), ws, cq);
      const double e0 = cpu_now();
      evaluate_contacts(c, s.wrench_options(), ws, cq);
      eval.push_back(cpu_now() - e0);
    }
  }
  Row r;
  r.object = name;
  r.fingers = n;
  r.faces = static_cast<int>(obj.mesh.F.cols());
  r.fc = static_cast<double>(fc) / frames;
  r.wall_med = bench::median(wall);
  r.wall_p99 = percentile(wall, 0.99);
  r.wall_max = *std::max_element(wall.begin(), wall.end());
  r.cpu_med = bench::median(cpu);
  r.cpu_p99 = percentile(cpu, 0.99);
  r.eval_med = bench::median(eval);
  r.eval_p99 = percentile(eval, 0.99);
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 20000;
  std::string write;
  bool trace = false;
  std::string cache;
  int only_fingers = 0;  // --fingers N: only the rows with N fingers
  for (int a = 1; a < argc; ++a) {
    const std::string arg = argv[a];
    if (arg == "--frames" && a + 1 < argc) frames = std::max(100, std::atoi(argv[++a]));
    else if (arg == "--write" && a + 1 < argc) write = argv[++a];
    else if (arg == "--quick") frames = 1000;
    else if (arg == "--sequence") trace = true;
    else if (arg == "--targets" && a + 1 < argc) cache = argv[++a];
    else if (arg == "--aggregate") g_dump_frames = false;
    else if (arg == "--fingers" && a + 1 < argc) only_fingers = std::atoi(argv[++a]);
    else {
      std::cerr << "usage: bench_assist [--frames N] [--quick] [--write docs/benchmarks.md] [--sequence [--targets FILE] [--aggregate]] [--fingers N]\n";
      return 2;
    }
  }
  const std::string load_before = load_average();
  ObjectOptions oo;
  oo.samples = 1500;
  oo.seed = 3;
  const GraspObject builtin = builtin_object("screwdriver", oo);
  LoadedMesh lm = load_mesh(std::string(GRASP_TOOL_TEST_DATA_DIR) + "/ycb/043_phillips_screwdriver.stl");
  const GraspObject ycb = make_object(std::move(lm.mesh), std::move(lm.report), "043_phillips_screwdriver", oo);
  std::vector<Row> rows;
  if (trace) {
    std::printf("object\tfingers\tframe\tcontacts\tforce_closure\tplacement_force_closure\tdirections\tcpu_us\t"
                "quality\tplacement_quality\tchecked_gains\n");
    for (int n = 3; n <= 5; ++n) {
      if (only_fingers && n != only_fingers) continue;
      measure("builtin", builtin, n, 0, true, cache);
      measure("ycb", ycb, n, 0, true, cache);
    }
    return 0;
  }
  for (int n = 3; n <= 5; ++n) {
    if (only_fingers && n != only_fingers) continue;
    rows.push_back(measure("screwdriver (built-in)", builtin, n, frames));
    rows.push_back(measure("043_phillips_screwdriver.stl", ycb, n, frames));
    const Row& r = rows.back();
    std::fprintf(stderr, "%d fingers done (ycb median %.1f us)\n", n, 1e6 * r.wall_med);
  }
  std::ostringstream os;
  os << "Measured " << bench::utc_now() << " on " << bench::cpu_model() << " (2 cores, shared with other jobs); "
     << bench::compiler_id() << ", Release. Load average " << load_before << " at the start, "
     << load_average() << " at the end.\n\n"
     << "Command (from the repository root): `build/cpp/bench/bench_assist --frames " << frames
     << " --write docs/benchmarks.md`\n\n"
     << "- Per frame: `AssistSession::update()` with " << frames << " frames per row (200 distinct "
     << "frames cycled after one warm-up pass): fingertips walked 0-3 cm along the surface from an "
     << "optimal power grasp (default search, 4000 evaluations, mu = 0.5, m = 8, L1), normal "
     << "forces 0.3-1.5 N. Includes the projection, the assignment, both evaluations and the "
     << "checked directions.\n"
     << "- wall: steady clock around each call (what a control loop sees, including time other "
     << "jobs hold the core); CPU: the thread's CPU time. Reference: one `evaluate_contacts()` "
     << "of the frame's contacts (CPU, median), measured in the same run; ratio = frame CPU "
     << "median / reference.\n\n"
     << "| object | faces | fingers | FC frames | wall median us | wall p99 us | wall max us | CPU median us | CPU p99 us | one evaluation us (median, p99) | frame / evaluation |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|\n";
  char buf[512];
  for (const Row& r : rows) {
    std::snprintf(buf, sizeof buf, "| %s | %d | %d | %.0f%% | %.1f | %.1f | %.0f | %.1f | %.1f | %.1f, %.1f | %.1fx |\n",
                  r.object.c_str(), r.faces, r.fingers, 100 * r.fc, 1e6 * r.wall_med, 1e6 * r.wall_p99,
                  1e6 * r.wall_max, 1e6 * r.cpu_med, 1e6 * r.cpu_p99, 1e6 * r.eval_med, 1e6 * r.eval_p99, r.cpu_med / r.eval_med);
    os << buf;
  }
  os << "\nTargets (issue 12, quiet machine): p99 <= 100 us for 3 fingers, <= 1 ms for 5 (C++).\n";
  std::cout << os.str();
  if (!write.empty())
    bench::replace_between_markers(write, "## Live assistance (issue 12)", "<!-- bench_assist:begin -->",
                                   "<!-- bench_assist:end -->", os.str());
  return 0;
}
