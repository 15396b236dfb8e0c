// Tests of contact_regions.hpp: the guarantee checked on every choice of one sample per
// region (or 1e5 random ones) by the full hull, connectivity, nesting in the fraction, the
// baseline inside the zones, shrinking near fraction 1, errors and the membership test.
#include "grasp_tool/contact_regions.hpp"

#include "grasp_tool/builtin_objects.hpp"
#include "grasp_tool/mesh_io.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <set>

namespace gt = grasp_tool;

namespace {

const std::string kYcb = GRASP_TOOL_TEST_DATA_DIR "/ycb";

struct Case {
  std::string object;  // built-in name or a YCB file stem
  double mu;
  gt::GraspType type;
};

std::string label(const Case& c) {
  return c.object + (c.type == gt::GraspType::Power ? " power" : " precision") + " mu " +
         std::to_string(c.mu);
}

const gt::GraspObject& object(const std::string& name, int samples = 2000) {
  static std::map<std::pair<std::string, int>, gt::GraspObject> cache;
  auto it = cache.find({name, samples});
  if (it != cache.end()) return it->second;
  gt::ObjectOptions oo;
  oo.samples = samples;
  oo.seed = 3;
  gt::GraspObject o;
  if (gt::is_builtin_object(name)) {
    o = gt::builtin_object(name, oo);
  } else {
    gt::LoadedMesh lm = gt::load_mesh(kYcb + "/" + name + ".stl");
    o = gt::make_object(std::move(lm.mesh), std::move(lm.report), name, oo);
  }
  return cache.emplace(std::make_pair(name, samples), std::move(o)).first->second;
}

gt::SearchProblem search_problem(const gt::GraspObject& o, double mu, gt::GraspType type,
                                 const gt::Wrench* external = nullptr) {
  gt::WrenchSpaceOptions wo;
  wo.torque_scale = o.radius;
  if (external) {
    wo.has_external_wrench = true;
    wo.external_wrench = *external;
  }
  const gt::GraspProblem gp(o.samples.points, o.samples.normals, mu, wo);
  return gt::SearchProblem(gp, 3, type);
}

std::vector<int> best_grasp(const gt::SearchProblem& sp) {
  gt::SearchOptions so;
  so.seed = 1;
  so.max_evaluations = 3000;
  so.threads = 2;
  const gt::SearchResult r = gt::optimize_grasp(sp, so);
  EXPECT_TRUE(r.found);
  return r.best.indices;
}

// Every choice of one sample per region when there are fewer than 1e6, else 1e5 random ones,
// evaluated by the full hull; returns the number checked and counts failures.
std::int64_t check_guarantee(const gt::SearchProblem& sp, const gt::ContactRegionsResult& r,
                             const std::string& what) {
  const int n = static_cast<int>(r.regions.size());
  double product = 1;
  for (const auto& g : r.regions) product *= static_cast<double>(g.samples.size());
  const bool exhaustive = product < 1e6;
  const std::int64_t count = exhaustive ? static_cast<std::int64_t>(product) : 100000;
  gt::GraspIndexMatrix grasps(count, n);
  std::mt19937 rng(11);
  for (std::int64_t row = 0; row < count; ++row) {
    std::int64_t rest = row;
    for (int i = 0; i < n; ++i) {
      const auto& s = r.regions[static_cast<std::size_t>(i)].samples;
      const std::int64_t size = static_cast<std::int64_t>(s.size());
      std::int64_t pick;
      if (exhaustive) {
        pick = rest % size;
        rest /= size;
      } else {
        pick = std::uniform_int_distribution<std::int64_t>(0, size - 1)(rng);
      }
      grasps(row, i) = s[static_cast<std::size_t>(pick)];
    }
  }
  const std::vector<gt::GraspQuality> q =
      gt::evaluate_grasps(sp.grasp_problem(), grasps, 2, gt::EvalMethod::FullHull);
  const double tol = 1e-12 * std::max(r.quality.precision, r.quality.epsilon);
  std::int64_t bad = 0;
  for (std::int64_t row = 0; row < count; ++row) {
    const gt::GraspQuality& g = q[static_cast<std::size_t>(row)];
    const bool ok = gt::qualifies(g) && g.epsilon >= r.epsilon_floor - tol &&
                    g.precision <= r.precision_ceiling + tol &&
                    (!sp.grasp_problem().options().has_external_wrench ||
                     g.external_margin >= r.external_floor - tol);
    if (!ok && bad++ < 3)
      ADD_FAILURE() << what << ": grasp row " << row << " fc " << g.force_closure << " eps "
                    << g.epsilon << " (floor " << r.epsilon_floor << ") precision " << g.precision
                    << " (ceiling " << r.precision_ceiling << ")";
  }
  EXPECT_EQ(bad, 0) << what << " of " << count << (exhaustive ? " (every choice)" : " (random)");
  return count;
}

void check_connected(const gt::SearchProblem& sp, const gt::ContactRegion& g, const std::string& what) {
  ASSERT_FALSE(g.samples.empty()) << what;
  EXPECT_EQ(g.samples[0], g.contact) << what;
  EXPECT_EQ(g.parent[0], -1) << what;
  ASSERT_EQ(g.samples.size(), g.parent.size()) << what;
  std::set<int> unique(g.samples.begin(), g.samples.end());
  EXPECT_EQ(unique.size(), g.samples.size()) << what << ": repeated samples";
  for (std::size_t e = 1; e < g.samples.size(); ++e) {
    const int p = g.parent[e];
    ASSERT_TRUE(p >= 0 && static_cast<std::size_t>(p) < e) << what << ": parent of entry " << e;
    const int a = g.samples[static_cast<std::size_t>(p)], b = g.samples[e];
    const int* nb = sp.neighbors(a);
    EXPECT_TRUE(std::find(nb, nb + sp.num_neighbors(), b) != nb + sp.num_neighbors())
        << what << ": " << b << " is not a kNN neighbour of its parent " << a;
    EXPECT_TRUE(sp.is_allowed(b)) << what;
  }
}

bool subset(const gt::ContactRegion& small, const gt::ContactRegion& large) {
  std::set<int> l(large.samples.begin(), large.samples.end());
  return std::all_of(small.samples.begin(), small.samples.end(), [&](int k) { return l.count(k) > 0; });
}

class RegionGuarantee : public ::testing::TestWithParam<Case> {};

TEST_P(RegionGuarantee, EveryChoiceMeetsTheGuaranteeAndRegionsAreConnected) {
  const Case c = GetParam();
  const gt::SearchProblem sp = search_problem(object(c.object), c.mu, c.type);
  const std::vector<int> grasp = best_grasp(sp);
  gt::RegionOptions ro;
  ro.fraction = 0.5;
  const gt::ContactRegionsResult r = gt::contact_regions(sp, grasp, ro);
  ASSERT_EQ(r.regions.size(), 3u);
  std::size_t total = 0;
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(r.regions[i].contact, grasp[i]);
    check_connected(sp, r.regions[i], label(c));
    total += r.regions[i].samples.size();
  }
  EXPECT_GT(total, 3u) << label(c) << ": every region is only its contact";
  if (c.type == gt::GraspType::Power) {
    EXPECT_DOUBLE_EQ(r.epsilon_floor, 0.5 * r.quality.epsilon);
  } else {
    EXPECT_DOUBLE_EQ(r.precision_ceiling, 2.0 * r.quality.precision);
  }
  check_guarantee(sp, r, label(c));
}

INSTANTIATE_TEST_SUITE_P(
    ObjectsAndScans, RegionGuarantee,
    ::testing::Values(Case{"screwdriver", 0.5, gt::GraspType::Power},
                      Case{"screwdriver", 0.3, gt::GraspType::Precision},
                      Case{"hammer", 0.3, gt::GraspType::Power},
                      Case{"hammer", 0.5, gt::GraspType::Precision},
                      Case{"tweezers", 0.5, gt::GraspType::Power},
                      Case{"tweezers", 0.3, gt::GraspType::Precision},
                      Case{"048_hammer", 0.5, gt::GraspType::Power},
                      Case{"048_hammer", 0.3, gt::GraspType::Power},
                      Case{"044_flat_screwdriver", 0.5, gt::GraspType::Precision}),
    [](const ::testing::TestParamInfo<Case>& info) {
      std::string s = info.param.object + (info.param.type == gt::GraspType::Power ? "_power" : "_precision") +
                      "_mu" + std::to_string(static_cast<int>(info.param.mu * 10));
      return s;
    });

TEST(ContactRegions, NestedInTheFractionAndShrinkingNearOne) {
  for (const Case& c : {Case{"hammer", 0.5, gt::GraspType::Power},
                        Case{"048_hammer", 0.5, gt::GraspType::Power},
                        Case{"screwdriver", 0.5, gt::GraspType::Precision}}) {
    const gt::SearchProblem sp = search_problem(object(c.object), c.mu, c.type);
    const std::vector<int> grasp = best_grasp(sp);
    std::vector<gt::ContactRegionsResult> r;
    for (double f : {0.2, 0.5, 0.8, 0.999}) {
      gt::RegionOptions ro;
      ro.fraction = f;
      r.push_back(gt::contact_regions(sp, grasp, ro));
    }
    std::size_t widest = 0, near_one = 0;
    for (std::size_t i = 0; i < 3; ++i) {
      for (std::size_t k = 1; k < r.size(); ++k)
        EXPECT_TRUE(subset(r[k].regions[i], r[k - 1].regions[i])) << label(c) << " finger " << i;
      widest += r[0].regions[i].samples.size();
      near_one += r.back().regions[i].samples.size();
    }
    if (c.type == gt::GraspType::Power) {
      EXPECT_GT(widest, 12u) << label(c);  // not just the contacts
      // At fraction 0.999 a finger keeps only samples whose wrenches lie (almost) beyond
      // every facet at its contact's vertices: its contact and at most a few more.
      EXPECT_LE(near_one, 3u + widest / 20) << label(c);
    } else {
      // Precision regions are bounded by force closure, not by the measure: every sample of
      // the 0.999 region keeps its largest wrench within Q / 0.999.
      for (const auto& g : r.back().regions)
        for (int k : g.samples) EXPECT_LE(sp.sample_wrench_norm(k), r.back().precision_ceiling);
    }
    check_guarantee(sp, r.back(), label(c) + " fraction 0.999");
  }
}

TEST(ContactRegions, ManyChoicesAreCheckedAtRandom) {
  // 10000 samples: more than 1e6 choices, so check_guarantee draws 1e5 of them.
  const gt::SearchProblem sp = search_problem(object("hammer", 10000), 0.5, gt::GraspType::Power);
  const std::vector<int> grasp = best_grasp(sp);
  gt::RegionOptions ro;
  ro.fraction = 0.2;
  const gt::ContactRegionsResult r = gt::contact_regions(sp, grasp, ro);
  double product = 1;
  for (const auto& g : r.regions) {
    check_connected(sp, g, "hammer 10000 samples");
    product *= static_cast<double>(g.samples.size());
  }
  EXPECT_GT(product, 1e6);
  EXPECT_EQ(check_guarantee(sp, r, "hammer 10000 samples"), 100000);
}

TEST(ContactRegions, HausdorffBaselineLiesInsideTheZones) {
  for (const Case& c : {Case{"screwdriver", 0.5, gt::GraspType::Power},
                        Case{"tweezers", 0.3, gt::GraspType::Precision}}) {
    const gt::SearchProblem sp = search_problem(object(c.object), c.mu, c.type);
    const std::vector<int> grasp = best_grasp(sp);
    gt::RegionOptions ro;
    ro.fraction = 0.5;
    const gt::ContactRegionsResult zones = gt::contact_regions(sp, grasp, ro);
    ro.method = gt::RegionMethod::Hausdorff;
    const gt::ContactRegionsResult hd = gt::contact_regions(sp, grasp, ro);
    EXPECT_GT(hd.delta, 0.0);
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_TRUE(subset(hd.regions[i], zones.regions[i])) << label(c) << " finger " << i;
      check_connected(sp, hd.regions[i], label(c) + " Hausdorff");
    }
    check_guarantee(sp, hd, label(c) + " Hausdorff");
  }
}

TEST(ContactRegions, ExternalWrenchKeepsConditionTwo) {
  const gt::GraspObject& o = object("hammer");
  // A load of a quarter of the grasp's epsilon scale along -z, at the centre.
  gt::Wrench w = gt::Wrench::Zero();
  w(2) = -0.05;
  const gt::SearchProblem sp = search_problem(o, 0.5, gt::GraspType::Power, &w);
  const std::vector<int> grasp = best_grasp(sp);
  gt::RegionOptions ro;
  ro.fraction = 0.5;
  const gt::ContactRegionsResult r = gt::contact_regions(sp, grasp, ro);
  EXPECT_GT(r.external_floor, 0.0);
  for (const auto& g : r.regions) check_connected(sp, g, "hammer with a load");
  check_guarantee(sp, r, "hammer with a load");
}

TEST(ContactRegions, BadInputIsRejected) {
  const gt::GraspObject& o = object("screwdriver");
  const gt::SearchProblem sp = search_problem(o, 0.5, gt::GraspType::Power);
  const std::vector<int> grasp = best_grasp(sp);
  for (double f : {0.0, -0.5, 1.5, std::nan("")}) {
    gt::RegionOptions ro;
    ro.fraction = f;
    EXPECT_THROW(gt::contact_regions(sp, grasp, ro), std::invalid_argument) << f;
  }
  EXPECT_THROW(gt::contact_regions(sp, {grasp[0], grasp[1]}), std::invalid_argument);
  EXPECT_THROW(gt::contact_regions(sp, {grasp[0], grasp[1], 100000}), std::invalid_argument);
  EXPECT_THROW(gt::contact_regions(sp, {grasp[0], grasp[0], grasp[0]}), std::invalid_argument);
  gt::WrenchSpaceOptions wo;
  wo.torque_scale = o.radius;
  wo.gws = gt::GwsType::LInfinity;
  const gt::SearchProblem linf(gt::GraspProblem(o.samples.points, o.samples.normals, 0.5, wo), 3,
                               gt::GraspType::Power);
  try {
    gt::contact_regions(linf, grasp);
    ADD_FAILURE() << "L-infinity accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("gws"), std::string::npos) << e.what();
  }
}

TEST(ContactRegions, LocateInRegion) {
  Eigen::Matrix3Xd P(3, 4);
  P << 0, 1, 2, 3,  //
      0, 0, 0, 0,   //
      0, 0, 0, 0;
  gt::ContactRegion g;
  g.samples = {1, 2};
  gt::RegionLocation a = gt::locate_in_region(P, g, Eigen::Vector3d(1.2, 0.1, 0));
  EXPECT_TRUE(a.inside);
  EXPECT_EQ(a.nearest, 1);
  EXPECT_NEAR(a.distance, std::hypot(0.2, 0.1), 1e-15);
  gt::RegionLocation b = gt::locate_in_region(P, g, Eigen::Vector3d(3.4, 0, 0));
  EXPECT_FALSE(b.inside);
  EXPECT_EQ(b.nearest, 2);
  EXPECT_NEAR(b.distance, 1.4, 1e-15);
  gt::RegionLocation off = gt::locate_in_region(P, g, Eigen::Vector3d(1, 0.5, 0), 0.4);
  EXPECT_FALSE(off.inside);  // nearest sample 1 is in the region, but 0.5 m away
  EXPECT_EQ(off.nearest, 1);
  EXPECT_TRUE(gt::locate_in_region(P, g, Eigen::Vector3d(1, 0.5, 0), 0.6).inside);
  EXPECT_THROW(gt::locate_in_region(P, g, Eigen::Vector3d::Zero(), -1.0), std::invalid_argument);
  EXPECT_THROW(gt::locate_in_region(P, gt::ContactRegion{}, Eigen::Vector3d::Zero()), std::invalid_argument);
  g.samples = {7};
  EXPECT_THROW(gt::locate_in_region(P, g, Eigen::Vector3d::Zero()), std::invalid_argument);
}

}  // namespace
