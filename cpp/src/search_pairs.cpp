// The pair-enumeration kernel (search_pairs.hpp).
#include "search_pairs.hpp"

#include <algorithm>
#include <limits>
#include <numeric>

namespace grasp_tool::detail {

bool enumerate_pairs(const Shared& sh, const PairQuery& q, PairBuffers& buf, std::vector<Candidate>& out) {
  const int K = sh.K;
  const SearchProblem& p = *sh.problem;
  const GraspProblem& gp = p.grasp_problem();
  const DirectionTable& tab = *q.table;
  const double t = q.t;
  static const std::vector<Wrench> kNone;
  const std::vector<Wrench>& ext = q.extra ? *q.extra : kNone;
  const int S = static_cast<int>(tab.dirs.size());
  const int E = static_cast<int>(ext.size());
  const int D = S + E;
  buf.ext_support.resize(static_cast<std::size_t>(K) * static_cast<std::size_t>(std::max(E, 1)));
  buf.ext_fixed.resize(static_cast<std::size_t>(std::max(E, 1)));
  if (E > 0) sample_support_many(sh, ext.data(), E, buf.ext_support.data());
  for (int x = 0; x < E; ++x) {
    const double* col = buf.ext_support.data() + static_cast<std::ptrdiff_t>(x) * K;
    double f = -std::numeric_limits<double>::infinity();
    for (int l = 0; l < q.num_fixed; ++l) f = std::max(f, col[q.fixed[l]]);
    buf.ext_fixed[static_cast<std::size_t>(x)] = f;
  }
  auto h = [&](int d, int k) {
    return d < S ? tab.column(d, K)[k] : buf.ext_support[static_cast<std::size_t>(d - S) * K + k];
  };
  auto fixed_h = [&](int d) {
    return d < S ? tab.fixed[static_cast<std::size_t>(d)] : buf.ext_fixed[static_cast<std::size_t>(d - S)];
  };
  const std::vector<int>& cand = *q.cand;
  // Per direction the fixed contacts do not cover (support <= t): the mask of the
  // candidates that do (one bit per sample). A pair qualifies only if every such
  // direction is covered by one of its two samples, so for a first sample k the possible
  // partners are the AND of the masks of the directions k leaves uncovered, taken from
  // the most constrained direction on (usually empty after a few words of work).
  const int kw = (K + 63) / 64;
  auto& req = buf.required;  // most constrained first
  req.clear();
  auto& masks = buf.masks;
  masks.assign(static_cast<std::size_t>(D) * kw, 0);
  auto& counts = buf.cover_count;
  counts.assign(static_cast<std::size_t>(D), 0);
  for (int d = 0; d < D; ++d) {
    if (fixed_h(d) > t) continue;  // the fixed contacts cover it
    std::uint64_t* md = masks.data() + static_cast<std::size_t>(d) * kw;
    int c = 0;
    for (int k : cand)
      if (h(d, k) > t) {
        md[k >> 6] |= 1ULL << (k & 63);
        ++c;
      }
    counts[static_cast<std::size_t>(d)] = c;
    req.push_back(d);
  }
  std::sort(req.begin(), req.end(), [&](int x, int y) {
    const int cx = counts[static_cast<std::size_t>(x)], cy = counts[static_cast<std::size_t>(y)];
    return cx != cy ? cx < cy : x < y;
  });
  auto& cmask = buf.cand_mask;
  cmask.assign(static_cast<std::size_t>(kw), 0);
  for (int k : cand) cmask[static_cast<std::size_t>(k >> 6)] |= 1ULL << (k & 63);
  const int fixed3 = q.fixed3;
  auto& lm = buf.line_moments;
  if (fixed3 >= 0) lm.resize(static_cast<std::size_t>(K));
  auto& acc = buf.acc;
  acc.resize(static_cast<std::size_t>(kw));
  auto& nzw = buf.acc_words;
  nzw.resize(static_cast<std::size_t>(kw));
  const int nc = static_cast<int>(cand.size());
  int stride = 7919 % std::max(nc, 1);
  while (nc > 1 && std::gcd(stride, nc) != 1) ++stride;
  const int offset = q.offset;
  if (fixed3 >= 0)
    for (int k : cand) lm[static_cast<std::size_t>(k)] = line_moment(gp, fixed3, k);
  std::int64_t visits = 0;
  const std::int64_t max_visits = q.max_visits < 0 ? std::numeric_limits<std::int64_t>::max() : q.max_visits;
  const std::size_t first = out.size();
  int v = 0;
  for (; v < nc && out.size() - first < q.max_pairs && visits < max_visits; ++v) {
    // A time limit or a cancel is noticed within a move too (the evaluations cannot change here).
    if ((v & 255) == 255 && q.stop && (*q.stop)()) break;
    const int k = cand[static_cast<std::size_t>((offset + static_cast<std::int64_t>(v) * stride) % nc)];
    // Partners k2 > k only: each unordered pair once. The partner set is kept as its
    // nonzero words (ascending): the first AND leaves few, and the later ones touch only
    // those (at 20000 samples a full AND was 313 words per direction).
    const int w0 = (k + 1) >> 6;
    if (w0 >= kw) continue;
    const std::uint64_t first_word = ((k + 1) & 63) != 0 ? ~0ULL << ((k + 1) & 63) : ~0ULL;
    int nz = -1;  // -1: no direction has cut yet (the set is cmask from w0)
    for (int d : req) {
      const std::uint64_t* md = masks.data() + static_cast<std::size_t>(d) * kw;
      if ((md[k >> 6] >> (k & 63)) & 1ULL) continue;  // k covers d
      int j = 0;
      if (nz < 0) {
        for (int w = w0; w < kw; ++w) {
          const std::uint64_t x = cmask[static_cast<std::size_t>(w)] & md[w] & (w == w0 ? first_word : ~0ULL);
          if (x) {
            acc[static_cast<std::size_t>(w)] = x;
            nzw[static_cast<std::size_t>(j++)] = w;
          }
        }
      } else {
        for (int i = 0; i < nz; ++i) {
          const int w = nzw[static_cast<std::size_t>(i)];
          const std::uint64_t x = acc[static_cast<std::size_t>(w)] & md[w];
          if (x) {
            acc[static_cast<std::size_t>(w)] = x;
            nzw[static_cast<std::size_t>(j++)] = w;
          }
        }
      }
      nz = j;
      if (nz == 0) break;
    }
    if (nz == 0) continue;
    if (nz < 0) {  // every direction covered by k (or by the fixed contacts)
      nz = 0;
      for (int w = w0; w < kw; ++w) {
        const std::uint64_t x = cmask[static_cast<std::size_t>(w)] & (w == w0 ? first_word : ~0ULL);
        if (x) {
          acc[static_cast<std::size_t>(w)] = x;
          nzw[static_cast<std::size_t>(nz++)] = w;
        }
      }
    }
    for (int i = 0; i < nz; ++i) {
      const int w = nzw[static_cast<std::size_t>(i)];
      for (std::uint64_t x = acc[static_cast<std::size_t>(w)]; x; x &= x - 1) {
        const int k2 = w * 64 + __builtin_ctzll(x);
        ++visits;
        if (!p.pair_ok(k, k2)) continue;
        if ((k == q.skip_a && k2 == q.skip_b) || (k == q.skip_b && k2 == q.skip_a)) continue;
        double b = std::numeric_limits<double>::infinity();
        if (fixed3 >= 0) {
          double pl, mi;
          support_pm(sh, k2, lm[static_cast<std::size_t>(k)], pl, mi);
          b = std::min(pl, mi);
          if (b <= t) continue;
          support_pm(sh, k, lm[static_cast<std::size_t>(k2)], pl, mi);
          b = std::min(b, std::min(pl, mi));
          if (b <= t) continue;
          support_pm(sh, fixed3, line_moment(gp, k, k2), pl, mi);
          b = std::min(b, std::min(pl, mi));
          if (b <= t) continue;
        }
        for (int d = 0; d < D && b > t; ++d) b = std::min(b, std::max(fixed_h(d), std::max(h(d, k), h(d, k2))));
        if (b <= t) continue;
        out.push_back(Candidate{b, 0.0, k, k2, q.seen});
      }
    }
  }
  return v >= nc;
}

}  // namespace grasp_tool::detail
