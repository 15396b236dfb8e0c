// Python bindings of search.hpp: one function that builds the SearchProblem and runs a
// strategy with the GIL released, returning plain arrays (python/grasp_tool/search.py
// wraps them in result objects). The progress callback is called from the calling thread
// (the search's master thread) with the GIL re-acquired; a Python exception raised in it
// (e.g. KeyboardInterrupt) cancels the search and is re-raised here.
#include "bindings.hpp"
#include "constraints.hpp"

#include "grasp_tool/search.hpp"

#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <memory>
#include <optional>

namespace py = pybind11;

namespace grasp_tool::bindings {
namespace {

py::dict run_search(const GraspProblem& problem, int contacts, GraspType type,
                    double max_aperture, double min_spacing,
                    const ExcludeBoxes& exclude_boxes, const AllowedMask& allowed,
                    int neighbors, SearchStrategy strategy, std::uint64_t seed,
                    std::int64_t max_evaluations, double max_seconds, int threads, int ggl_size,
                    int population, int generations, double mutation_probability,
                    double seed_fraction, int starts, bool certify, double certify_seconds,
                    const py::object& progress, double precision_share) {
  const GraspConstraints c = search_constraints(exclude_boxes, allowed, max_aperture, min_spacing);
  SearchOptions o;
  o.strategy = strategy;
  o.seed = seed;
  o.max_evaluations = max_evaluations;
  o.max_seconds = max_seconds;
  o.threads = threads;
  o.ggl_size = ggl_size;
  o.population = population;
  o.generations = generations;
  o.mutation_probability = mutation_probability;
  o.seed_fraction = seed_fraction;
  o.starts = starts;
  o.precision_share = precision_share;
  o.certify = certify;
  o.certify_seconds = certify_seconds;

  // Python errors raised by the callback, kept (with the GIL) until the search returns.
  auto error = std::make_shared<std::optional<py::error_already_set>>();
  const bool has_progress = !progress.is_none();
  SearchProgress cb = [&progress, error, has_progress](std::int64_t done, std::int64_t total) {
    py::gil_scoped_acquire gil;
    try {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
      if (has_progress) {
        py::object r = progress(done, total);
        if (!r.is_none() && !r.cast<bool>()) return false;  // an explicit False cancels
      }
      return true;
    } catch (py::error_already_set& e) {
      *error = std::move(e);
      return false;
    }
  };

  std::optional<SearchProblem> sp;
  SearchResult r;
  {
    py::gil_scoped_release release;
    sp.emplace(problem, contacts, type, c, neighbors, threads);
    r = optimize_grasp(*sp, o, cb);
  }
  if (error->has_value()) {
    py::error_already_set e = std::move(**error);
    error->reset();
    throw e;
  }

  const int n = contacts;
  const py::ssize_t rows = static_cast<py::ssize_t>(r.ggl.size());
  py::array_t<int> ggl_idx({rows, static_cast<py::ssize_t>(n)});
  py::array_t<double> ggl_eps(rows), ggl_prec(rows);
  py::array_t<bool> ggl_fc(rows);
  auto gi = ggl_idx.mutable_unchecked<2>();
  auto ge = ggl_eps.mutable_unchecked<1>();
  auto gp = ggl_prec.mutable_unchecked<1>();
  auto gf = ggl_fc.mutable_unchecked<1>();
  for (py::ssize_t i = 0; i < rows; ++i) {
    const GraspRecord& g = r.ggl[static_cast<std::size_t>(i)];
    for (int j = 0; j < n; ++j) gi(i, j) = g.indices[static_cast<std::size_t>(j)];
    ge(i) = g.quality.epsilon;
    gp(i) = g.quality.precision;
    gf(i) = qualifies(g.quality);
  }
  py::dict stats;
  stats["evaluations"] = r.stats.evaluations;
  stats["seed_evaluations"] = r.stats.seed_evaluations;
  stats["force_closure"] = r.stats.force_closure;
  stats["pruned"] = r.stats.pruned;
  stats["infeasible"] = r.stats.infeasible;
  stats["generations"] = r.stats.generations;
  stats["children"] = r.stats.children;
  stats["tasks"] = r.stats.tasks;
  stats["threads"] = r.stats.threads;
  stats["seconds"] = r.stats.seconds;
  stats["cancelled"] = r.stats.cancelled;
  stats["time_limited"] = r.stats.time_limited;
  py::dict out;
  out["found"] = r.found;
  out["best_indices"] = r.best.indices;
  out["best_quality"] = quality_dict(r.best.quality);
  out["ggl_indices"] = ggl_idx;
  out["ggl_epsilon"] = ggl_eps;
  out["ggl_precision"] = ggl_prec;
  out["ggl_force_closure"] = ggl_fc;
  out["stats"] = stats;
  if (r.certificate.requested) {
    const SearchCertificate& c = r.certificate;
    py::dict cert;
    cert["complete"] = c.complete;
    cert["upper_bound"] = c.upper_bound;
    cert["gap"] = c.gap;
    cert["anchors"] = c.anchors;
    cert["anchors_done"] = c.anchors_done;
    cert["evaluations"] = c.evaluations;
    cert["pairs"] = c.pairs;
    cert["improved"] = c.improved;
    cert["seconds"] = c.seconds;
    out["certificate"] = cert;
  } else {
    out["certificate"] = py::none();
  }
  out["history"] = py::array_t<double>(static_cast<py::ssize_t>(r.history.size()), r.history.data());
  out["allowed_samples"] = sp->allowed_samples().size();
  return out;
}

}  // namespace

void bind_search(py::module_& m) {
  const SearchOptions defaults;
  py::enum_<GraspType>(m, "GraspType")
      .value("Power", GraspType::Power)
      .value("Precision", GraspType::Precision);
  py::enum_<SearchStrategy>(m, "SearchStrategy")
      .value("Paper", SearchStrategy::Paper)
      .value("Default", SearchStrategy::Default);
  m.def("optimize_grasp", &run_search, py::arg("problem"), py::arg("contacts"), py::arg("type"),
        py::arg("max_aperture"), py::arg("min_spacing"), py::arg("exclude_boxes"),
        py::arg("allowed"), py::arg("neighbors"), py::arg("strategy"), py::arg("seed"),
        py::arg("max_evaluations"), py::arg("max_seconds"), py::arg("threads"),
        py::arg("ggl_size"), py::arg("population") = defaults.population,
        py::arg("generations") = defaults.generations,
        py::arg("mutation_probability") = defaults.mutation_probability,
        py::arg("seed_fraction") = defaults.seed_fraction, py::arg("starts") = defaults.starts,
        py::arg("certify") = defaults.certify, py::arg("certify_seconds") = defaults.certify_seconds,
        py::arg("progress") = py::none(),
        py::arg("precision_share") = defaults.precision_share,
        "Grasp search over the sample of `problem` (search.hpp); returns a dict of arrays. "
        "Use grasp_tool.optimize().");
}

}  // namespace grasp_tool::bindings
