// Hull benchmark (issue 2): our QuickHull against libqhull_r "Qt" and CGAL on the same point
// sets: 6-D grasp wrench spaces (synthetic cone sets and random grasps on the YCB hammer) and
// 3-D clouds (in a ball, on a sphere). Every set is also checked: our hull must agree with
// qhull (hull vertices, volume, number of facet hyperplanes) and keep its own contract, and
// CGAL must agree with qhull (volume, vertex count), so a wrong answer is never timed
// silently. See bench/README.md.
#include <grasp_tool/hull.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bench_common.hpp"
#include "reference_hulls.hpp"

#ifndef GRASP_TOOL_TEST_DATA_DIR
#define GRASP_TOOL_TEST_DATA_DIR "tests/data"
#endif
#ifndef GRASP_BENCH_BUILD_FLAGS
#define GRASP_BENCH_BUILD_FLAGS "build flags unknown"
#endif

namespace {

struct Config {
  bool quick = false;
  bool check = false;
  std::string write_path;
  std::string mesh = std::string(GRASP_TOOL_TEST_DATA_DIR) + "/ycb/048_hammer.stl";
  int sets6 = 200;   // 6-D sets per size and source
  int reps = 3;      // runs per set and method; the fastest counts (filters other jobs' noise)
  unsigned long long seed = 20261213;
  double relative_tolerance = -1;  // ours; < 0: the HullOptions default
  std::string command;
};

[[noreturn]] void usage(const std::string& problem) {
  std::cerr << "bench_hull: " << problem << "\n"
            << "usage: bench_hull [--quick] [--check] [--write docs/benchmarks.md] [--mesh file.stl]\n"
            << "                  [--sets N] [--reps R] [--seed S] [--wall] [--relative-tolerance T]\n"
            << "  --quick   a few sets per size, no 100k-point clouds (seconds)\n"
            << "  --check   exit 1 if any hull disagrees with qhull\n"
            << "  --write   replace the bench_hull block of the Hull section of that file\n"
            << "  --wall    time with the wall clock instead of the thread's CPU time\n"
            << "  --relative-tolerance  HullOptions::relative_tolerance of ours (default: the library's)\n";
  std::exit(2);
}

Config parse(int argc, char** argv) {
  Config cfg;
  std::ostringstream cmd;
  for (int i = 0; i < argc; ++i) cmd << (i ? " " : "") << argv[i];
  cfg.command = cmd.str();
  auto value = [&](int& i) -> std::string {
    if (i + 1 >= argc) usage(std::string("option ") + argv[i] + " needs a value");
    return argv[++i];
  };
  auto positive = [&](const std::string& opt, const std::string& v) {
    char* end = nullptr;
    const long n = std::strtol(v.c_str(), &end, 10);
    if (!end || *end || n < 1) usage(opt + " expects a positive integer, got '" + v + "'");
    return static_cast<int>(n);
  };
  bool sets_given = false, reps_given = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--quick") cfg.quick = true;
    else if (a == "--check") cfg.check = true;
    else if (a == "--wall") bench::use_wall_clock = true;
    else if (a == "--relative-tolerance") {
      const std::string v = value(i);
      char* end = nullptr;
      cfg.relative_tolerance = std::strtod(v.c_str(), &end);
      if (!end || *end || !(cfg.relative_tolerance >= 0))
        usage("--relative-tolerance expects a number >= 0, got '" + v + "'");
    }
    else if (a == "--write") cfg.write_path = value(i);
    else if (a == "--mesh") cfg.mesh = value(i);
    else if (a == "--sets") { cfg.sets6 = positive(a, value(i)); sets_given = true; }
    else if (a == "--reps") { cfg.reps = positive(a, value(i)); reps_given = true; }
    else if (a == "--seed") cfg.seed = static_cast<unsigned long long>(positive(a, value(i)));
    else if (a == "--help" || a == "-h") usage("help");
    else usage("unknown argument '" + a + "'");
  }
  if (cfg.quick) {
    if (!sets_given) cfg.sets6 = 4;
    if (!reps_given) cfg.reps = 1;
  }
  return cfg;
}

/// Figures of one table row: medians of per-set times, means of per-set facet counts.
struct Row {
  std::string set;
  int dim = 0, points = 0, sets = 0;
  std::vector<double> t_ours, t_ours_volume, t_qhull, t_cgal;
  std::vector<double> f_ours, f_qhull, f_cgal, hyperplanes;
  int mismatch_ours = 0, mismatch_cgal = 0;
};

/// Our hull, timed; the workspace and result are reused across calls (the intended use).
/// `like_qhull` computes what qhull "Qt" gives (facets, normals, offsets, neighbours, vertices);
/// `defaults` adds the volume (HullOptions defaults), which the checks use.
struct OurHull {
  grasp_tool::HullWorkspace ws;
  grasp_tool::HullResult res;
  grasp_tool::HullOptions like_qhull, defaults;
  OurHull() { like_qhull.compute_volume = false; }
  std::string error;  ///< what a run threw since the caller last cleared it
  double run(const Eigen::MatrixXd& pts, const grasp_tool::HullOptions& opt) {
    const double t0 = bench::now_seconds();
    try {
      grasp_tool::convex_hull(pts, opt, ws, res);
    } catch (const std::exception& e) {  // reported as a mismatch, not a crash of the benchmark
      error = e.what();
      res = grasp_tool::HullResult{};
    }
    return bench::now_seconds() - t0;
  }
};

bool close_rel(double a, double b, double tol) { return std::abs(a - b) <= tol * std::max(std::abs(a), std::abs(b)); }

int mismatch_reports = 0;
void report(const std::string& row, int set, const std::string& what) {
  if (++mismatch_reports <= 20) std::cerr << "MISMATCH " << row << " set " << set << ":" << what << "\n";
}

/// Why our hull (res, with volume) disagrees with qhull's on points p, or breaks its own
/// contract (hull.hpp: unit normals, every point within `tolerance` below every facet, vertices
/// = the ids used by facets); empty if all is well.
std::string compare_ours(const grasp_tool::HullResult& o, const bench::ReferenceHull& q, const Eigen::MatrixXd& p,
                         double vol_tol) {
  std::ostringstream why;
  why.precision(12);
  const int d = static_cast<int>(p.rows());
  const int nf = o.num_facets();
  if (o.rank != d) why << " rank " << o.rank << " (qhull full-dimensional);";
  if (o.vertices != q.vertices) why << " vertices " << o.vertices.size() << " vs qhull " << q.vertices.size() << ";";
  if (!close_rel(o.volume, q.volume, vol_tol)) why << " volume " << o.volume << " vs qhull " << q.volume << ";";
  const double scale = p.cwiseAbs().maxCoeff();
  const int oh = bench::count_hyperplanes(d, o.normals, o.offsets, o.neighbors, scale);
  if (oh != q.num_hyperplanes) why << " facet hyperplanes " << oh << " vs qhull " << q.num_hyperplanes << ";";
  std::vector<int> used(o.facets);
  std::sort(used.begin(), used.end());
  used.erase(std::unique(used.begin(), used.end()), used.end());
  if (used != o.vertices) why << " facets use " << used.size() << " points, vertices lists " << o.vertices.size() << ";";
  const Eigen::Map<const Eigen::MatrixXd> normals(o.normals.data(), d, nf);
  const double worst_norm = nf ? (normals.colwise().norm().array() - 1.0).abs().maxCoeff() : 0.0;
  if (worst_norm > 1e-9) why << " normal length off by " << worst_norm << ";";
  // Every point below every facet (a subset of the points for the largest 3-D sets: cost N x F).
  const Eigen::Map<const Eigen::VectorXd> offsets(o.offsets.data(), nf);
  const Eigen::Index stride = std::max<Eigen::Index>(1, p.cols() * static_cast<Eigen::Index>(nf) / 20000000);
  double worst_above = -1e300;
  for (Eigen::Index k = 0; k < p.cols(); k += stride)
    worst_above = std::max(worst_above, (normals.transpose() * p.col(k) - offsets).maxCoeff());
  if (nf && worst_above > o.tolerance + 1e-12 * scale)
    why << " a point is " << worst_above << " above a facet (tolerance " << o.tolerance << ");";
  return why.str();
}

/// Why CGAL's hull disagrees with qhull's; empty if it agrees (checks the references too).
std::string compare_cgal(const bench::ReferenceHull& c, const bench::ReferenceHull& q, double vol_tol) {
  std::ostringstream why;
  why.precision(12);
  if (!c.ok) why << " " << c.error << ";";
  if (c.num_vertices != q.num_vertices) why << " vertices " << c.num_vertices << " vs qhull " << q.num_vertices << ";";
  if (!close_rel(c.volume, q.volume, vol_tol)) why << " volume " << c.volume << " vs qhull " << q.volume << ";";
  return why.str();
}

/// Times every method on every set (interleaved, so load from other jobs hits all alike),
/// checks the answers, and fills the row.
void run_row(Row& row, const std::vector<Eigen::MatrixXd>& sets, int reps, int warmup, OurHull& ours) {
  const double vol_tol = 1e-8;
  const int d = row.dim;
  const auto cgal = [d](const Eigen::MatrixXd& p) { return d == 6 ? bench::cgal_hull_6d(p) : bench::cgal_hull_3d(p); };
  // Warm-up: caches, allocator pools, our workspace capacity.
  for (std::size_t s = 0; s < std::min<std::size_t>(sets.size(), static_cast<std::size_t>(warmup)); ++s) {
    ours.run(sets[s], ours.defaults);
    bench::qhull_hull(sets[s], "Qt");
    cgal(sets[s]);
  }
  row.sets = static_cast<int>(sets.size());
  for (std::size_t s = 0; s < sets.size(); ++s) {
    const Eigen::MatrixXd& p = sets[s];
    double best_ours = 1e300, best_ours_volume = 1e300, best_q = 1e300, best_c = 1e300;
    bench::ReferenceHull q, c;
    ours.error.clear();
    for (int r = 0; r < reps; ++r) {
      best_ours = std::min(best_ours, ours.run(p, ours.like_qhull));
      q = bench::qhull_hull(p, "Qt");
      best_q = std::min(best_q, q.seconds);
      c = cgal(p);
      best_c = std::min(best_c, c.seconds);
      best_ours_volume = std::min(best_ours_volume, ours.run(p, ours.defaults));  // last: checked
    }
    row.t_qhull.push_back(best_q);
    row.t_cgal.push_back(best_c);
    row.f_qhull.push_back(q.num_facets);
    row.f_cgal.push_back(c.num_facets);
    row.hyperplanes.push_back(q.num_hyperplanes);
    row.t_ours.push_back(best_ours);
    row.t_ours_volume.push_back(best_ours_volume);
    row.f_ours.push_back(ours.res.num_facets());
    const int si = static_cast<int>(s);
    if (!q.ok) {
      report(row.set, si, " qhull failed: " + q.error);
      ++row.mismatch_ours;
      ++row.mismatch_cgal;
      continue;
    }
    const std::string why = ours.error.empty() ? compare_ours(ours.res, q, p, vol_tol) : " threw: " + ours.error;
    if (!why.empty()) {
      ++row.mismatch_ours;
      report(row.set, si, " ours:" + why);
    }
    const std::string whyc = compare_cgal(c, q, vol_tol);
    if (!whyc.empty()) {
      ++row.mismatch_cgal;
      report(row.set, si, " CGAL:" + whyc);
    }
  }
}

std::string fmt(double x, int digits = 3) {
  if (!(x == x)) return "-";
  char buf[64];
  if (x >= 100) std::snprintf(buf, sizeof buf, "%.0f", x);
  else if (x >= 10) std::snprintf(buf, sizeof buf, "%.*f", std::max(0, digits - 2), x);
  else if (x >= 1) std::snprintf(buf, sizeof buf, "%.*f", digits - 1, x);
  else {
    int dec = digits;
    for (double y = x; y > 0 && y < 0.1; y *= 10) ++dec;
    std::snprintf(buf, sizeof buf, "%.*f", dec, x);
  }
  return buf;
}

std::string ms(const std::vector<double>& t) { return fmt(1e3 * bench::median(t)); }
std::string ratio(const std::vector<double>& num, const std::vector<double>& den) {
  return fmt(bench::median(num) / bench::median(den), 3) + "x";
}

std::string table(const std::vector<Row>& rows) {
  std::ostringstream os;
  os << "| set | dim | points | sets | ours ms | facets | ours +volume ms | qhull Qt ms | facets | CGAL ms | facets "
        "| qhull Qt / ours | CGAL / ours | hyperplanes | mismatches ours, CGAL |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Row& r : rows) {
    os << "| " << r.set << " | " << r.dim << " | " << r.points << " | " << r.sets << " | " << ms(r.t_ours) << " | "
       << fmt(bench::mean(r.f_ours), 4) << " | " << ms(r.t_ours_volume) << " | " << ms(r.t_qhull) << " | " << fmt(bench::mean(r.f_qhull), 4) << " | "
       << ms(r.t_cgal) << " | " << fmt(bench::mean(r.f_cgal), 4) << " | " << ratio(r.t_qhull, r.t_ours) << " | "
       << ratio(r.t_cgal, r.t_ours) << " | " << fmt(bench::mean(r.hyperplanes), 4) << " | " << r.mismatch_ours
       << ", " << r.mismatch_cgal << " |\n";
  }
  return os.str();
}

/// The targets, judged on the medians of this run.
std::string targets(const std::vector<Row>& rows) {
  std::ostringstream os;
  bool all = true;
  os << "Targets (issue 2), speed-up of the median over qhull \"Qt\":";
  for (const Row& r : rows) {
    const double need = r.dim == 3 ? 1.0 : (r.points <= 40 ? 20.0 : 5.0);
    const double got = bench::median(r.t_qhull) / bench::median(r.t_ours);
    if (!(got >= need)) {
      all = false;
      os << " " << r.set << " " << r.points << " points " << fmt(got) << "x < " << fmt(need) << "x;";
    }
  }
  os << (all ? " all met (>= 20x at 24-40 points in 6-D, >= 5x at 64, >= 1x in 3-D)." : " the rest met.");
  return os.str();
}

}  // namespace

int main(int argc, char** argv) {
  const Config cfg = parse(argc, argv);
  std::mt19937_64 rng(cfg.seed);
  const double mu = 0.5;
  const int edges = 8;
  bench::GraspObject hammer;
  bench::SurfaceSample sample;
  try {
    hammer = bench::make_grasp_object(bench::read_binary_stl(cfg.mesh));
    sample = bench::sample_surface(hammer, 4096, rng);
  } catch (const std::exception& e) {
    std::cerr << "bench_hull: " << e.what() << " (--mesh)\n";
    return 2;
  }

  OurHull ours;
  if (cfg.relative_tolerance >= 0)
    ours.like_qhull.relative_tolerance = ours.defaults.relative_tolerance = cfg.relative_tolerance;
  std::vector<Row> rows;
  const int contact_counts[] = {3, 4, 5, 8};
  for (const std::string source : {"synthetic GWS", "hammer GWS"}) {
    for (int contacts : contact_counts) {
      Row row;
      row.set = source;
      row.dim = 6;
      row.points = contacts * edges;
      std::vector<Eigen::MatrixXd> sets;
      for (int s = 0; s < cfg.sets6; ++s)
        sets.push_back(source == "synthetic GWS" ? bench::synthetic_gws(contacts, mu, edges, rng)
                                                 : bench::random_grasp_gws(hammer, sample, contacts, mu, edges, rng));
      run_row(row, sets, cfg.reps, cfg.quick ? 1 : 3, ours);
      std::cerr << "done: " << row.set << " " << row.points << " points\n";
      rows.push_back(std::move(row));
    }
  }
  struct Cloud { const char* name; int points; int sets; };
  std::vector<Cloud> clouds;
  for (const char* name : {"ball", "sphere"}) {
    if (cfg.quick) {
      clouds.push_back({name, 1000, 2});
      clouds.push_back({name, 10000, 1});
    } else {
      clouds.push_back({name, 1000, 41});
      clouds.push_back({name, 10000, 15});
      clouds.push_back({name, 100000, 5});
    }
  }
  for (const Cloud& cl : clouds) {
    Row row;
    row.set = std::string("3-D ") + cl.name;
    row.dim = 3;
    row.points = cl.points;
    std::vector<Eigen::MatrixXd> sets;
    for (int s = 0; s < cl.sets; ++s)
      sets.emplace_back(std::string(cl.name) == "ball" ? bench::random_in_ball(cl.points, rng)
                                                       : bench::random_on_sphere(cl.points, rng));
    run_row(row, sets, cfg.reps, cfg.quick ? 1 : 3, ours);
    std::cerr << "done: " << row.set << " " << row.points << " points\n";
    rows.push_back(std::move(row));
  }

  int mismatches = 0;
  for (const Row& r : rows) mismatches += r.mismatch_ours + r.mismatch_cgal;
  std::ostringstream md;
  const std::string runs = cfg.reps > 1 ? "the best of " + std::to_string(cfg.reps) + " runs" : std::string("one run");
  md << "Measured " << bench::utc_now() << " on " << bench::cpu_model() << " ("
     << std::thread::hardware_concurrency() << " cores, shared with other jobs); " << bench::compiler_id() << ", "
     << GRASP_BENCH_BUILD_FLAGS << "; libqhull_r " << bench::qhull_version() << "; CGAL " << bench::cgal_version()
     << ".\n\nCommand (from the repository root): `" << cfg.command << "`\n\n"
     << "- Times (ms): median over the sets of each set's time, " << runs << " after a warm-up, all methods on a "
     << "set in turn; clock: "
     << (bench::use_wall_clock ? "wall time." : "CPU time of the benchmark thread (the timed code is single-threaded; "
                                                 "this leaves out the time other jobs hold the core).")
     << "\n- \"ours\": what qhull \"Qt\" gives (facets, normals, offsets, neighbours, vertices; "
        "`compute_volume = false`); \"ours +volume\": the `HullOptions` defaults. One workspace reused.\n"
        "- \"facets\": mean per set of each method's simplicial output (qhull \"Qt\" triangles, CGAL hull cells); "
        "they triangulate the polytope's non-simplicial facets differently. \"hyperplanes\": mean number of the "
        "polytope's facets (qhull's, coplanar pieces joined).\n"
     << "- 6-D sets: contacts x " << edges << " cone edges, mu = " << mu << "; synthetic: contacts on the unit sphere, "
     << "rho = 1; hammer: contacts from " << sample.points.cols() << " area-weighted samples of `048_hammer.stl`, rho = "
     << fmt(hammer.rho, 3) << " m. 3-D: uniform in the unit ball, on the unit sphere.\n"
     << "- Mismatches: sets where ours disagrees with qhull (hull vertices, volume to 1e-8, hyperplanes), and "
        "where CGAL does (vertex count, volume).\n\n"
     << table(rows) << "\n" << targets(rows) << "\n";
  std::cout << md.str();
  if (mismatches) std::cerr << "bench_hull: " << mismatches << " mismatching sets\n";
  if (!cfg.write_path.empty()) {
    try {
      bench::replace_between_markers(cfg.write_path, "## Hull (issue 2)", "<!-- bench_hull:begin -->",
                                     "<!-- bench_hull:end -->", md.str());
    } catch (const std::exception& e) {
      std::cerr << "bench_hull: " << e.what() << " (--write)\n";
      return 2;
    }
  }
  return cfg.check && mismatches ? 1 : 0;
}
