// The sizes and indices a mesh file declares are checked before assimp reads it
// (cpp/src/mesh_size_check.cpp), in-process too; and the counts every call accepts are bounded
// (threads, cone edges, samples). The files are the hostile corpus of tests/data/hostile.
#include "grasp_tool/mesh_io.hpp"
#include "grasp_tool/sampling.hpp"
#include "grasp_tool/wrench_space.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace gt = grasp_tool;

namespace {

const std::string kHostile = GRASP_TOOL_TEST_DATA_DIR "/hostile/";

std::string load_error(const std::string& path, bool isolate) {
  gt::LoadOptions o;
  o.isolate = isolate;
  try {
    gt::load_mesh(path, o);
  } catch (const gt::MeshError& e) {
    return e.what();
  }
  return "(loaded)";
}

std::string write(const std::string& name, const std::string& text) {
  const auto p = std::filesystem::temp_directory_path() / ("grasp_tool_size_check_" + name);
  std::ofstream(p, std::ios::binary) << text;
  return p.string();
}

}  // namespace

TEST(MeshSizeCheck, DeclaredSizesBeyondTheFileAreMeshErrorsBeforeAssimp) {
  const std::pair<const char*, const char*> cases[] = {
      {"ply_vertex_count_huge.ply", "the PLY header declares 4294967295 vertex elements"},
      {"off_count_huge.off", "the OFF header declares 2000000000 vertices and 2000000000 faces"},
      {"glb_length_huge.glb", "its header declares 4294967280 bytes"},
      {"glb_chunk_length_huge.glb", "chunk at byte 12 declares 4294967280 bytes"},
      {"stl_count_2e32.stl", "the header declares 4294967295 triangles"},
      {"off_face_index_out_of_range.off", "OFF face 4 refers to vertex index 77, but the file declares 4"},
      {"off_truncated.off", "the OFF header declares 4 vertices and 4 faces, more than a file of 40 bytes"},
  };
  for (bool isolate : {false, true})  // in-process too: the checks come before assimp
    for (const auto& [file, want] : cases) {
      const std::string got = load_error(kHostile + file, isolate);
      EXPECT_NE(got.find(kHostile + file), std::string::npos) << got;
      EXPECT_NE(got.find(want), std::string::npos) << file << ": " << got;
    }
}

// A count the size check lets through (a list takes at least its count's bytes) is stopped
// by the reader's address-space limit (mesh_reader_main.cpp): 3.2 GB asked for, far below
// what the machine could overcommit. Sanitizer builds run the reader without the limit.
TEST(MeshSizeCheck, ReaderMemoryLimitStopsAHugeAllocation) {
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  GTEST_SKIP() << "the reader has no memory limit under a sanitizer";
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
  GTEST_SKIP() << "the reader has no memory limit under a sanitizer";
#endif
#endif
  const std::string got = load_error(kHostile + "ply_list_count_huge.ply", true);
  EXPECT_NE(got.find("needs more memory than a file of its size may"), std::string::npos) << got;
}

TEST(MeshSizeCheck, ValidFilesStillLoad) {
  const std::string tetra_v = "0 0 0\n0.05 0 0\n0 0.05 0\n0 0 0.05\n";
  const std::string off = write("tetra.off", "OFF\n# a comment\n4 4 0\n" + tetra_v +
                                                 "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n");
  const std::string off_inline = write("inline.off", "OFF 4 4 0\n" + tetra_v +
                                                         "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n");
  const std::string ply = write("tetra.ply",
                                "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n"
                                "property float y\nproperty float z\nelement face 4\n"
                                "property list uchar int vertex_indices\nend_header\n" + tetra_v +
                                "3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n");
  for (const std::string& p : {off, off_inline, ply}) {
    const gt::LoadedMesh m = gt::load_mesh(p);
    EXPECT_EQ(m.mesh.F.cols(), 4) << p;
    std::filesystem::remove(p);
  }
}

TEST(Limits, ThreadsConeEdgesAndSamplesAreBounded) {
  gt::Mesh tetra;
  tetra.V.resize(3, 4);
  tetra.V << 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1;
  tetra.F.resize(3, 4);
  tetra.F << 0, 0, 0, 1, 2, 1, 3, 2, 1, 3, 2, 3;
  gt::SampleOptions o;
  o.threads = 1000000;  // crashed OpenMP before the bound
  EXPECT_THROW(gt::sample_surface(tetra, o), std::invalid_argument);
  o.threads = 1;
  o.count = gt::kMaxSamples + 1;
  EXPECT_THROW(gt::sample_surface(tetra, o), std::invalid_argument);
  EXPECT_THROW(gt::friction_cone_edges(Eigen::Vector3d::UnitZ(), 0.5, 1000000000), std::invalid_argument);
  EXPECT_EQ(gt::friction_cone_edges(Eigen::Vector3d::UnitZ(), 0.5, 1024).cols(), 1024);
}
