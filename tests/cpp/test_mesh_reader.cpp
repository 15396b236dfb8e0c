// The isolated mesh reader (grasp_tool_mesh_reader started with posix_spawn): it is found,
// every way it can fail gives the documented MeshError or runtime_error (fake readers written
// here as shell scripts, so each failure is certain rather than up to assimp's bugs), and
// isolated loads from several threads while other threads allocate and run OpenMP work
// finish in bounded time with the same meshes as a sequential load.
#include "grasp_tool/builtin_objects.hpp"
#include "grasp_tool/mesh_io.hpp"
#include "grasp_tool/quality.hpp"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <future>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace gt = grasp_tool;
namespace fs = std::filesystem;

namespace {

// An OBJ is always read in isolation (only a size-checked binary STL is read in-process).
const std::string kObj = GRASP_TOOL_TEST_DATA_DIR "/ycb/044_flat_screwdriver.obj";

// A fake reader: an executable shell script with `body`.
std::string fake_reader(const std::string& name, const std::string& body) {
  const fs::path dir = fs::temp_directory_path() / ("gt_fake_readers_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::ofstream(p) << "#!/bin/sh\n" << body << "\n";
  fs::permissions(p, fs::perms::owner_all);
  return p.string();
}

std::string load_error(const gt::LoadOptions& options) {
  try {
    gt::load_mesh(kObj, options);
  } catch (const gt::MeshError& e) {
    return std::string("MeshError: ") + e.what();
  } catch (const std::runtime_error& e) {
    return std::string("runtime_error: ") + e.what();
  }
  return "no error";
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

}  // namespace

TEST(MeshReader, FoundAndExecutable) {
  const std::string p = gt::mesh_reader_path();
  ASSERT_FALSE(p.empty());
  EXPECT_EQ(fs::path(p).filename(), "grasp_tool_mesh_reader");
  EXPECT_EQ(::access(p.c_str(), X_OK), 0) << p;
}

TEST(MeshReader, EnvironmentVariableOverrides) {
  ::setenv("GRASP_TOOL_MESH_READER", "/nonexistent/reader", 1);
  const std::string p = gt::mesh_reader_path();
  const std::string err = load_error({});
  ::unsetenv("GRASP_TOOL_MESH_READER");
  EXPECT_EQ(p, "/nonexistent/reader");
  EXPECT_TRUE(contains(err, "runtime_error: " + kObj + ": cannot read the file in isolation"))
      << err;
  EXPECT_TRUE(contains(err, "cannot start the reader '/nonexistent/reader'")) << err;
  EXPECT_NE(gt::mesh_reader_path(), "/nonexistent/reader");
}

TEST(MeshReader, CrashIsAMeshError) {
  gt::LoadOptions o;
  o.reader = fake_reader("crash", "kill -SEGV $$");
  const std::string err = load_error(o);
  EXPECT_TRUE(contains(err, "MeshError: " + kObj + ": the mesh reader (assimp) crashed on this "
                                                   "file (signal 11"))
      << err;
}

TEST(MeshReader, HangIsStoppedAtTheTimeout) {
  gt::LoadOptions o;
  o.reader = fake_reader("hang", "exec sleep 60");
  o.timeout = 1.0;
  const auto t0 = std::chrono::steady_clock::now();
  const std::string err = load_error(o);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_TRUE(contains(err, "MeshError: " + kObj + ": reading did not finish within 1 s")) << err;
  EXPECT_GE(s, 0.9);
  EXPECT_LT(s, 20.0);
}

TEST(MeshReader, SilentOrGarbledReaderIsAMeshError) {
  gt::LoadOptions o;
  o.reader = fake_reader("silent", "exit 0");
  EXPECT_TRUE(contains(load_error(o), "the mesh reader stopped before sending the mesh"))
      << load_error(o);
  o.reader = fake_reader("garbled", "echo hello there, this is not a mesh");
  EXPECT_TRUE(contains(load_error(o), "the mesh reader sent a garbled reply")) << load_error(o);
}

TEST(MeshReader, ReaderErrorsPassThrough) {
  // The real reader on a file assimp rejects: its MeshError message comes back unchanged.
  const fs::path p = fs::temp_directory_path() / ("gt_garbage_" + std::to_string(::getpid()) + ".obj");
  std::ofstream(p) << "this is not a mesh\n";
  try {
    gt::load_mesh(p.string());
    ADD_FAILURE();
  } catch (const gt::MeshError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(p.string() + ": ", 0), 0u) << e.what();
  }
  fs::remove(p);
}

TEST(MeshReader, MissingReaderIsARuntimeError) {
  gt::LoadOptions o;
  o.reader = "/nonexistent/grasp_tool_mesh_reader";
  EXPECT_TRUE(contains(load_error(o), "runtime_error: ")) << load_error(o);
  o.isolate = false;  // in-process needs no reader
  EXPECT_NO_THROW(gt::load_mesh(kObj, o));
}

// The host of the issue: threads that allocate and an OpenMP team at work while other
// threads load meshes in isolation. A fork without exec here could deadlock in the child on
// a lock another thread held; posix_spawn + exec cannot. Bounded: a hang fails the test.
TEST(MeshReader, IsolatedLoadsInABusyMultithreadedProcess) {
  const gt::LoadedMesh ref = gt::load_mesh(kObj);
  const gt::GraspObject obj = gt::builtin_object("hammer", [] {
    gt::ObjectOptions o;
    o.samples = 300;
    return o;
  }());
  gt::WrenchSpaceOptions wo;
  wo.torque_scale = obj.radius;
  const gt::GraspProblem problem(obj.samples.points, obj.samples.normals, 0.5, wo);
  gt::GraspIndexMatrix grasps(400, 3);
  for (int r = 0; r < grasps.rows(); ++r)
    for (int c = 0; c < 3; ++c) grasps(r, c) = (r * 7 + c * 101) % obj.samples.points.cols();

  std::atomic<bool> stop{false};
  std::atomic<long> allocations{0}, batches{0};
  std::vector<std::thread> busy;
  for (int t = 0; t < 2; ++t)
    busy.emplace_back([&] {
      while (!stop) {
        std::vector<std::unique_ptr<std::vector<double>>> v;
        for (int i = 0; i < 64; ++i) v.push_back(std::make_unique<std::vector<double>>(1000 + i));
        ++allocations;
      }
    });
  busy.emplace_back([&] {
    while (!stop) {
      const std::vector<gt::GraspQuality> q = gt::evaluate_grasps(problem, grasps, 2);
      if (q.size() == static_cast<std::size_t>(grasps.rows())) ++batches;
    }
  });

  auto loads = std::async(std::launch::async, [&] {
    std::vector<std::future<bool>> loaders;
    for (int t = 0; t < 3; ++t)
      loaders.push_back(std::async(std::launch::async, [&] {
        bool same = true;
        for (int i = 0; i < 4; ++i) {
          const gt::LoadedMesh m = gt::load_mesh(kObj);
          same = same && m.mesh.V == ref.mesh.V && m.mesh.F == ref.mesh.F;
        }
        return same;
      }));
    bool all = true;
    for (auto& l : loaders) all = l.get() && all;
    return all;
  });
  if (loads.wait_for(std::chrono::seconds(180)) != std::future_status::ready) {
    std::fprintf(stderr, "isolated loads did not finish within 180 s: deadlock\n");
    std::_Exit(1);  // the stuck threads cannot be joined
  }
  stop = true;
  for (std::thread& t : busy) t.join();
  EXPECT_TRUE(loads.get());
  EXPECT_GT(allocations.load(), 0);
  EXPECT_GT(batches.load(), 0);
}
