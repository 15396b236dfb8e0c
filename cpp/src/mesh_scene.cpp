// Reading mesh files through assimp: every mesh of the scene with its node transform. Works
// with assimp 5.2 (Debian 12) and 5.4 (Debian 13): only API present in both is used.
#include "mesh_scene.hpp"

#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <Eigen/Core>
#include <Eigen/LU>

#include <limits>
#include <utility>

namespace grasp_tool::detail {
namespace {

[[noreturn]] void fail(const std::string& path, const std::string& what) {
  throw MeshError(path + ": " + what);
}

Eigen::Matrix4d to_eigen(const aiMatrix4x4& m) {
  Eigen::Matrix4d r;
  r << m.a1, m.a2, m.a3, m.a4, m.b1, m.b2, m.b3, m.b4, m.c1, m.c2, m.c3, m.c4, m.d1, m.d2,
      m.d3, m.d4;
  return r;
}

// Counts what the scene holds below `node` so the arrays are allocated once.
void count(const aiScene& scene, const aiNode& node, long& nv, long& nf) {
  for (unsigned i = 0; i < node.mNumMeshes; ++i) {
    if (node.mMeshes[i] >= scene.mNumMeshes) continue;
    const aiMesh& mesh = *scene.mMeshes[node.mMeshes[i]];
    nv += mesh.mNumVertices;
    nf += mesh.mNumFaces;
  }
  for (unsigned c = 0; c < node.mNumChildren; ++c)
    if (node.mChildren[c]) count(scene, *node.mChildren[c], nv, nf);
}

// Appends the triangles of every mesh below `node`, transformed by the accumulated node
// transform. Points and lines are skipped; indices are checked (a malformed file must not
// make us read out of bounds).
void collect(const aiScene& scene, const aiNode& node, const Eigen::Matrix4d& parent,
             const std::string& path, Mesh& out, long& nv, long& nf, int depth) {
  if (depth > 1000) fail(path, "scene graph deeper than 1000 nodes (a cycle?)");
  const Eigen::Matrix4d T = parent * to_eigen(node.mTransformation);
  const Eigen::Matrix3d A = T.topLeftCorner<3, 3>();
  const Eigen::Vector3d b = T.topRightCorner<3, 1>();
  const bool mirrored = A.determinant() < 0;  // a reflection flips the winding
  for (unsigned i = 0; i < node.mNumMeshes; ++i) {
    if (node.mMeshes[i] >= scene.mNumMeshes) fail(path, "a node refers to a missing mesh");
    const aiMesh& mesh = *scene.mMeshes[node.mMeshes[i]];
    const long base = nv;
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
      const aiVector3D& p = mesh.mVertices[v];
      out.V.col(nv++) = A * Eigen::Vector3d(p.x, p.y, p.z) + b;
    }
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      if (face.mNumIndices != 3) continue;
      int idx[3];
      for (int k = 0; k < 3; ++k) {
        if (face.mIndices[k] >= mesh.mNumVertices) fail(path, "a face index is out of range");
        idx[k] = static_cast<int>(base + face.mIndices[k]);
      }
      if (mirrored) std::swap(idx[1], idx[2]);
      out.F.col(nf++) << idx[0], idx[1], idx[2];
    }
  }
  for (unsigned c = 0; c < node.mNumChildren; ++c)
    if (node.mChildren[c]) collect(scene, *node.mChildren[c], T, path, out, nv, nf, depth + 1);
}

}  // namespace

bool scene_extension_supported(const std::string& ext) {
  Assimp::Importer importer;
  return importer.IsExtensionSupported(ext);
}

Mesh read_scene(const std::string& path, const std::string& ext) {
  Assimp::Importer importer;
  // Keep the axes of the file (docs/conventions.md: "axes as in the mesh file").
  importer.SetPropertyBool(AI_CONFIG_IMPORT_COLLADA_IGNORE_UP_DIRECTION, true);
  // Only positions are needed: dropping the rest keeps assimp from doing work on them.
  importer.SetPropertyInteger(AI_CONFIG_PP_RVC_FLAGS,
                              aiComponent_NORMALS | aiComponent_TANGENTS_AND_BITANGENTS |
                                  aiComponent_COLORS | aiComponent_TEXCOORDS |
                                  aiComponent_BONEWEIGHTS | aiComponent_ANIMATIONS |
                                  aiComponent_TEXTURES | aiComponent_LIGHTS |
                                  aiComponent_CAMERAS | aiComponent_MATERIALS);
  // Welding by position is ours (validate_mesh), across meshes too; assimp only triangulates.
  const aiScene* scene =
      importer.ReadFile(path, aiProcess_Triangulate | aiProcess_RemoveComponent);
  if (!scene) {
    std::string why = importer.GetErrorString();
    if (why.empty()) why = "unknown reason";
    if (why.find("bad_alloc") != std::string::npos)  // the reader's memory limit, or the machine's
      fail(path, "cannot be read as '" + ext + "': it needs more memory than a file of its size "
                 "may (assimp: " + why + "); it probably declares more data than it holds");
    fail(path, "cannot be read as '" + ext + "' (assimp: " + why + ")");
  }
  if (!scene->mRootNode) fail(path, "the file holds no scene");

  long nv = 0, nf = 0;
  count(*scene, *scene->mRootNode, nv, nf);
  if (nv > std::numeric_limits<int>::max() / 2 || nf > std::numeric_limits<int>::max() / 2)
    fail(path, "too many vertices or faces for 32-bit indices");
  Mesh mesh;
  mesh.V.resize(3, nv);
  mesh.F.resize(3, nf);
  long v = 0, f = 0;
  collect(*scene, *scene->mRootNode, Eigen::Matrix4d::Identity(), path, mesh, v, f, 0);
  mesh.V.conservativeResize(3, v);
  mesh.F.conservativeResize(3, f);
  if (f == 0)
    fail(path, "holds no triangles (" + std::to_string(scene->mNumMeshes) +
                   " meshes, none with faces of three or more vertices)");
  return mesh;
}

}  // namespace grasp_tool::detail
