// The support-direction table and its bounds (search_directions.hpp).
#include "search_directions.hpp"

#include <algorithm>
#include <cmath>

namespace grasp_tool::detail {

Shared make_shared_state(const SearchProblem& problem) {
  Shared sh;
  sh.problem = &problem;
  sh.type = problem.type();
  sh.n = problem.contacts();
  sh.K = problem.num_samples();
  sh.m = problem.grasp_problem().cone_edges();
  sh.linf = problem.grasp_problem().options().gws == GwsType::LInfinity;
  sh.exact_precision = sh.type == GraspType::Precision && !sh.linf;
  return sh;
}

void sample_support(const Shared& sh, const Wrench& u, Eigen::RowVectorXd& buf, double* out) {
  const WrenchMatrix& W = sh.problem->grasp_problem().sample_wrenches();
  buf.noalias() = u.transpose() * W;
  const Eigen::Map<const Eigen::MatrixXd> M(buf.data(), sh.m, sh.K);
  // Under L-infinity a contact's set is conv({0} U {w_kj}): its support is clamped at 0, and
  // the sum over the contacts is the support of the Minkowski sum (issue 21).
  if (sh.linf)
    Eigen::Map<Eigen::RowVectorXd>(out, sh.K) = M.colwise().maxCoeff().cwiseMax(0.0);
  else
    Eigen::Map<Eigen::RowVectorXd>(out, sh.K) = M.colwise().maxCoeff();
}

void sample_support_many(const Shared& sh, const Wrench* dirs, int count, double* out) {
  const WrenchMatrix& W = sh.problem->grasp_problem().sample_wrenches();
  const int K = sh.K, m = sh.m;
  // Blocks of directions against one sample's cone edges at a time: one pass over the
  // wrenches per block. Each product is Eigen's 6-D dot, as in support_pm() (the same
  // rounding, so bounds compared with a threshold decide the same way).
  constexpr int kBlock = 32;
  double best[kBlock];
  for (int x0 = 0; x0 < count; x0 += kBlock) {
    const int nx = std::min(kBlock, count - x0);
    for (int k = 0; k < K; ++k) {
      for (int x = 0; x < nx; ++x) best[x] = -std::numeric_limits<double>::infinity();
      for (int e = 0; e < m; ++e) {
        const auto w = W.col(static_cast<Eigen::Index>(k) * m + e);
        for (int x = 0; x < nx; ++x) best[x] = std::max(best[x], dirs[x0 + x].dot(w));
      }
      for (int x = 0; x < nx; ++x)
        out[static_cast<std::ptrdiff_t>(x0 + x) * K + k] = sh.linf ? std::max(best[x], 0.0) : best[x];
    }
  }
}

void fill_base_support(Shared& sh) {
  sh.base_support.resize(static_cast<std::size_t>(sh.K) * sh.base_dirs.size());
  Eigen::RowVectorXd buf;
  for (std::size_t s = 0; s < sh.base_dirs.size(); ++s)
    sample_support(sh, sh.base_dirs[s], buf, sh.base_support.data() + static_cast<std::ptrdiff_t>(s) * sh.K);
}

void init_base_directions(Shared& sh) {
  sh.base_dirs.clear();
  for (int a = 0; a < 6; ++a)
    for (double s : {1.0, -1.0}) {
      Wrench u = Wrench::Zero();
      u[a] = s;
      sh.base_dirs.push_back(u);
    }
  const int count = kSphere;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int part = 0; part < 2; ++part)
    for (int j = 0; j < count; ++j) {
      const double z = 1.0 - (2.0 * j + 1.0) / count;
      const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
      Wrench u = Wrench::Zero();
      u.segment<3>(3 * part) << r * std::cos(golden * j), r * std::sin(golden * j), z;
      sh.base_dirs.push_back(u);
    }
  fill_base_support(sh);
}

void add_ggl_directions(Shared& sh, const std::vector<GraspRecord>& ggl) {
  if (sh.type != GraspType::Power) return;
  for (std::size_t r = 0; r < ggl.size() && r < 16; ++r) {
    const Wrench& u = ggl[r].quality.weakest_direction;
    bool novel = u.squaredNorm() > 0.5;
    for (const Wrench& d : sh.base_dirs) novel = novel && d.dot(u) <= kNovelDirection;
    if (novel) sh.base_dirs.push_back(u);
  }
  fill_base_support(sh);
}

Key exact_key(const Shared& sh, const GraspQuality& q, const int* idx) {
  Key k;
  if (!qualifies(q)) return k;
  if (sh.type == GraspType::Power) {
    k.a = q.epsilon;
  } else if (sh.exact_precision) {
    double mx = 0, sum = 0;
    for (int i = 0; i < sh.n; ++i) {
      const double p = sh.problem->sample_wrench_norm(idx[i]);
      mx = std::max(mx, p);
      sum += p;
    }
    k.a = -mx;
    k.b = -sum;
  } else {
    k.a = -q.precision;
  }
  return k;
}

bool separating_direction(const Eigen::Ref<const WrenchMatrix>& W, Wrench& u, Eigen::VectorXd& dots) {
  const Eigen::Index N = W.cols();
  if (N == 0) return false;
  Wrench x = W.col(0);
  const double scale = W.colwise().norm().maxCoeff();
  for (int it = 0; it < 200; ++it) {
    Eigen::Index j = 0;
    dots.noalias() = W.transpose() * x;
    dots.minCoeff(&j);
    const Wrench d = W.col(j) - x;
    const double gap = -x.dot(d);  // x.x - w_j.x >= |x| * (|x| - dist) / ...
    if (gap <= 1e-12 * scale * scale) break;
    const double t = std::min(1.0, gap / d.squaredNorm());
    x += t * d;
  }
  const double len = x.norm();
  if (!(len > 1e-9 * scale)) return false;
  u = -x / len;
  return true;
}

void support_pm(const Shared& sh, int k, const Wrench& v, double& plus, double& minus) {
  const WrenchMatrix& W = sh.problem->grasp_problem().sample_wrenches();
  double hi = -std::numeric_limits<double>::infinity(), lo = std::numeric_limits<double>::infinity();
  for (int e = 0; e < sh.m; ++e) {
    const double d = v.dot(W.col(static_cast<Eigen::Index>(k) * sh.m + e));
    hi = std::max(hi, d);
    lo = std::min(lo, d);
  }
  plus = hi;
  minus = -lo;
}

Wrench line_moment(const GraspProblem& gp, int a, int b) {
  const Eigen::Vector3d ra = gp.points().col(a) - gp.options().center;
  Eigen::Vector3d d = gp.points().col(b) - gp.points().col(a);
  Wrench v;
  if (!(d.norm() > 0)) return Wrench::Zero();
  d.normalize();
  v << -d.cross(ra), gp.options().torque_scale * d;
  return v.normalized();
}

void moment_directions(const GraspProblem& gp, int fixed, std::vector<Wrench>& out) {
  const Eigen::Vector3d ra = gp.points().col(fixed) - gp.options().center;
  const double rho = gp.options().torque_scale;
  const int count = 26;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int q = 0; q < count; ++q) {
    const double z = 1.0 - (2.0 * q + 1.0) / count;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const Eigen::Vector3d b(r * std::cos(golden * q), r * std::sin(golden * q), z);
    Wrench u;
    u << ra.cross(b) / rho, b;
    out.push_back(u.normalized());
  }
}

void DirectionTable::reset(const Shared& sh, int learned) {
  dirs = sh.base_dirs;
  ids.resize(dirs.size());
  for (std::size_t s = 0; s < ids.size(); ++s) ids[s] = static_cast<std::int64_t>(s);
  next_id = static_cast<std::int64_t>(dirs.size());
  next_replace = static_cast<int>(dirs.size());
  max_dirs = static_cast<int>(dirs.size()) + learned;
  support.resize(static_cast<std::size_t>(sh.K) * static_cast<std::size_t>(max_dirs));
  std::copy(sh.base_support.begin(), sh.base_support.end(), support.begin());
  fixed.resize(static_cast<std::size_t>(max_dirs));
}

int DirectionTable::add_direction(const Shared& sh, const Wrench& u) {
  if (!(u.squaredNorm() > 0.5)) return -1;
  for (const Wrench& d : dirs)
    if (d.dot(u) > kNovelDirection) return -1;
  int slot;
  if (static_cast<int>(dirs.size()) < max_dirs) {
    slot = static_cast<int>(dirs.size());
    dirs.push_back(u);
    ids.push_back(next_id);
  } else {  // replace the oldest learned direction, keep the base ones
    const int base = static_cast<int>(sh.base_dirs.size());
    slot = next_replace;
    next_replace = base + (next_replace + 1 - base) % (max_dirs - base);
    dirs[static_cast<std::size_t>(slot)] = u;
    ids[static_cast<std::size_t>(slot)] = next_id;
  }
  ++next_id;
  sample_support(sh, u, buf, support.data() + static_cast<std::ptrdiff_t>(slot) * sh.K);
  return slot;
}

}  // namespace grasp_tool::detail
