#pragma once
/// @file mesh_io.hpp
/// Reading mesh files (assimp), the one part of the library in the `grasp_tool::mesh` target.
/// Everything else about meshes (validation, mass properties, GraspObject) is in mesh.hpp and
/// the `grasp_tool::core` target, which needs no assimp. No assimp header is included here.
///
/// Isolation: by default a file is read by a small executable, `grasp_tool_mesh_reader`,
/// started with posix_spawn (fork + exec, safe in a multithreaded process), that sends the
/// triangles back through a pipe; a reader crash or hang on a corrupt file becomes a MeshError.
/// mesh_reader_path() says where the reader is looked for (docs/cpp.md).

#include "grasp_tool/mesh.hpp"
#include "grasp_tool/mesh_export.hpp"

#include <string>

namespace grasp_tool {

/// How to interpret the file's numbers and how to read it. Give at most one of `scale` and
/// `units`.
struct LoadOptions {
  /// Factor from file units to metres; 0 means "not given". Must be finite and > 0 if given.
  double scale = 0.0;
  /// Unit of the file: "m", "cm", "mm", "in" (also "um", "ft"); empty means "not given".
  /// Neither given: metres.
  std::string units;
  /// Read the file in a separate process (the reader executable), so that a reader crash or
  /// hang on a corrupt file becomes a MeshError instead of taking the caller down (POSIX;
  /// costs a few ms). A binary STL whose size matches its triangle count is always read
  /// in-process: its fixed-size records cannot make the reader overrun.
  bool isolate = true;
  /// Seconds the isolated reader may take before it is stopped (MeshError).
  double timeout = 120.0;
  /// Path of the reader executable for isolated reads; empty: mesh_reader_path().
  std::string reader;
};

/// A mesh read from a file, validated, in metres (file frame).
struct LoadedMesh {
  Mesh mesh;
  MeshReport report;         ///< report.warnings also holds load and unit warnings
  double scale = 1.0;        ///< metres per file unit that was applied
  std::string units = "m";   ///< the unit applied ("" when a bare scale factor was given)
};

/// Reads every triangle of every mesh of the scene in `path` (any format assimp reads; an OBJ
/// whose .mtl is missing is fine), applying node transforms, then scales to metres and
/// validates. A size over 3 m or under 5 mm across adds a warning naming the unit the file
/// looks like. Thread-safe (each call has its own importer and reader process).
/// @throws MeshError naming `path` and the problem (missing, a directory, empty, unknown
///         format, unreadable, reader crashed or timed out, no triangles, non-finite
///         coordinates, zero area).
/// @throws std::invalid_argument for bad options.
/// @throws std::runtime_error when an isolated read cannot start its reader (not found, or
///         posix_spawn failed); the message says where it was looked for.
GRASP_TOOL_MESH_API LoadedMesh load_mesh(const std::string& path, const LoadOptions& options = {});

/// The reader executable an isolated load_mesh() starts when LoadOptions::reader is empty:
/// the environment variable GRASP_TOOL_MESH_READER when set, else the first executable
/// `grasp_tool_mesh_reader` found next to the binary holding this library (shared library,
/// Python module or program), in the libexec folder beside its lib folder, in the configured
/// install prefix's libexec folder, or in the build tree. Empty when none is found.
GRASP_TOOL_MESH_API std::string mesh_reader_path();

}  // namespace grasp_tool
