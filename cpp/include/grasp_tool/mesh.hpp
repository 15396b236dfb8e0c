#pragma once
/// @file mesh.hpp
/// Triangle meshes of grasped objects: loading (assimp), validation, units, mass properties,
/// and the assembled object a grasp search works on.
///
/// Frames (docs/conventions.md). `load_mesh()` and `validate_mesh()` keep the coordinates of
/// the file, scaled to metres ("file frame"). `mass_properties()` reports the centre of mass in
/// the frame of the mesh it is given. `make_object()` translates everything into the *object
/// frame*, whose origin is the centre of mass (the area centroid for an open mesh) and whose
/// axes are those of the file: in a GraspObject the vertices, the samples and
/// `center_of_mass` (which is then the zero vector) all live in that one frame, and
/// `frame_origin` is where that origin lies in the file frame (file point = object point +
/// frame_origin).
///
/// Orientation: faces are wound counter-clockwise seen from outside (outward normals);
/// the samples carry *inward* unit normals.

#include <Eigen/Core>

#include <stdexcept>
#include <optional>
#include <string>
#include <vector>

namespace grasp_tool {

/// A mesh could not be loaded or is unusable (no triangles, NaN coordinates, zero area...).
/// The message names the file (or "<arrays>" / the built-in name) and the problem.
class MeshError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// An indexed triangle mesh.
struct Mesh {
  Eigen::Matrix3Xd V;  ///< 3 x nv vertex positions, metres
  Eigen::Matrix3Xi F;  ///< 3 x nf vertex indices (0-based), counter-clockwise seen from outside
};

/// How to interpret the file's numbers. Give at most one of `scale` and `units`.
struct LoadOptions {
  /// Factor from file units to metres; 0 means "not given". Must be finite and > 0 if given.
  double scale = 0.0;
  /// Unit of the file: "m", "cm", "mm", "in" (also "um", "ft"); empty means "not given".
  /// Neither given: metres.
  std::string units;
  /// Read the file in a forked child process, so that a reader crash or hang on a corrupt
  /// file becomes a MeshError instead of taking the caller down (POSIX; costs a few ms).
  /// A binary STL whose size matches its triangle count is always read in-process: its
  /// fixed-size records cannot make the reader overrun.
  bool isolate = true;
  /// Seconds the isolated reader may take before it is stopped (MeshError).
  double timeout = 120.0;
};

/// Metres per `unit` ("m" 1, "cm" 0.01, "mm" 0.001, "in" 0.0254, "um" 1e-6, "ft" 0.3048);
/// throws std::invalid_argument naming the accepted units otherwise.
double unit_scale(const std::string& unit);

/// The factor applied to a file's numbers and the unit's name, from LoadOptions-style
/// arguments: the one place where `scale` and `units` are checked and resolved.
struct UnitScale {
  double scale = 1.0;       ///< metres per file unit
  std::string units = "m";  ///< the unit applied ("" when a bare scale factor was given)
};

/// Resolves `scale` (empty: not given) and `units` (empty: not given): neither gives metres.
/// @throws std::invalid_argument for both given, a scale that is not finite and > 0, or an
///         unknown unit; the message starts with `what` (e.g. the file name).
UnitScale resolve_units(std::optional<double> scale, const std::string& units,
                        const std::string& what);

/// What validation found and fixed. Counts refer to the input of validate_mesh().
struct MeshReport {
  bool closed = false;          ///< every edge has exactly two faces, consistently wound
  int welded_vertices = 0;      ///< vertices removed: merged (same position) or unreferenced
  int degenerate_faces = 0;     ///< faces with a repeated vertex after welding, removed (zero-area
                                ///< faces with three distinct vertices are kept and only counted
                                ///< in a warning: they keep the surface closed)
  int duplicate_faces = 0;      ///< faces with the same three vertices as another, removed
  int flipped_faces = 0;        ///< faces re-wound to agree with their neighbours
  int boundary_edges = 0;       ///< edges with one face
  int nonmanifold_edges = 0;    ///< edges with more than two faces
  int components = 0;           ///< edge-connected components
  double area = 0.0;            ///< total surface area, m^2
  std::vector<std::string> warnings;  ///< human-readable, one per issue found
};

/// Validates and repairs `mesh` in place: welds vertices with identical positions, removes
/// unreferenced vertices, degenerate and duplicate faces, makes the winding consistent and
/// outward (each closed component gets a positive signed volume unless it lies inside another
/// component's bounding box, i.e. is a cavity). Throws MeshError (message prefixed by `name`)
/// for no triangles, non-finite coordinates, out-of-range indices or zero total area.
MeshReport validate_mesh(Mesh& mesh, const std::string& name);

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
/// looks like. Throws MeshError naming `path` and the problem (missing, a directory, empty,
/// unknown format, unreadable, reader crashed or timed out, no triangles, non-finite
/// coordinates, zero area) and
/// std::invalid_argument for bad options.
LoadedMesh load_mesh(const std::string& path, const LoadOptions& options = {});

/// Appends a warning to `warnings` when `mesh` (metres) is over 3 m or under 5 mm across,
/// naming the unit it looks like it was written in. `scale` is the factor that was applied.
void check_size(const Mesh& mesh, double scale, std::vector<std::string>& warnings);

/// Density or mass of a uniform solid; give at most one (0 means "not given").
struct MassOptions {
  double density = 0.0;  ///< kg/m^3
  double mass = 0.0;     ///< kg
  /// Density used when neither is given, kg/m^3 (water, close to many plastics and woods).
  static constexpr double default_density = 1000.0;
};

/// Mass properties of a uniform solid bounded by a mesh.
struct MassProperties {
  bool closed = false;            ///< from MeshReport::closed; false: the fallback below
  double volume = 0.0;            ///< m^3 (open mesh: |signed volume|, an estimate)
  double area = 0.0;              ///< m^2
  double density = 0.0;           ///< kg/m^3
  double mass = 0.0;              ///< kg
  Eigen::Vector3d center_of_mass = Eigen::Vector3d::Zero();  ///< in the mesh's frame, m
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  ///< about center_of_mass, kg m^2
};

/// Exact integrals over the solid (signed tetrahedra from the origin, Eberly's polynomial
/// form, evaluated relative to the bounding-box centre for accuracy). For `closed == false`
/// the centre is the area centroid of the surface and the inertia is that of a thin shell of
/// the same mass (docs/conventions.md); the caller warns. Throws std::invalid_argument when
/// both density and mass are given, or one is not finite and > 0, or (closed) the volume is 0.
MassProperties mass_properties(const Mesh& mesh, bool closed, const MassOptions& options = {});

/// max_k |V_k - c| over the vertices: the default torque scale rho (docs/conventions.md).
double object_radius(const Eigen::Matrix3Xd& V, const Eigen::Vector3d& c);

/// Points on the surface with inward unit normals (sampling.hpp fills it).
struct SurfaceSample {
  Eigen::Matrix3Xd points;   ///< 3 x K, metres
  Eigen::Matrix3Xd normals;  ///< 3 x K inward unit normals
  Eigen::VectorXi faces;     ///< K face indices the points lie on
};

/// Everything a grasp search needs about one object, in the object frame (see the file
/// comment): origin at the centre of mass, axes of the file, metres.
struct GraspObject {
  std::string name;             ///< file stem, built-in name, or "<arrays>"
  Mesh mesh;                    ///< object frame
  MeshReport report;            ///< report.warnings: every warning of load and analysis
  MassProperties mass;          ///< center_of_mass is the zero vector (object frame)
  Eigen::Vector3d frame_origin = Eigen::Vector3d::Zero();  ///< the origin in the file frame, m
  double radius = 0.0;          ///< max |v - c| over the vertices, m
  SurfaceSample samples;        ///< object frame, inward normals
  double scale = 1.0;           ///< metres per file unit applied
  std::string units = "m";
};

/// How make_object() samples the surface (see sampling.hpp for the methods).
struct ObjectOptions {
  MassOptions mass;
  int samples = 2000;           ///< K >= 0
  unsigned long long seed = 0;
  bool even = false;            ///< blue-noise (sample elimination) instead of i.i.d. by area
  int threads = 0;              ///< OpenMP threads of the sampling; <= 0: all (samples do not depend on it)
};

/// Assembles a GraspObject from a validated mesh in the file frame: mass properties (warning
/// and area-centroid fallback for an open mesh), translation into the object frame, radius,
/// samples. `report` is moved into the result, with warnings appended.
GraspObject make_object(Mesh mesh, MeshReport report, const std::string& name,
                        const ObjectOptions& options = {});

}  // namespace grasp_tool
