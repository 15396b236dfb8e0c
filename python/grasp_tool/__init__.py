"""grasp-tool: optimal force-closure grasps and live assistance for tele-operated grippers.

The numerical core is C++ (``grasp_tool._core``); this package re-exports it and adds the
pure-Python parts (command line, results, visuals).
"""
from ._core import __version__
from .hull import convex_hull
from .quality import grasp_quality, evaluate_grasps, grasp_matrix, ellipsoids, gravity_wrench
from .objects import load_object, builtin_objects, MeshError
from .search import optimize
from .results import read_grasps
from .assist import AssistSession

__all__ = [
    "__version__",
    "convex_hull",
    "grasp_quality",
    "evaluate_grasps",
    "grasp_matrix",
    "ellipsoids",
    "gravity_wrench",
    "load_object",
    "builtin_objects",
    "MeshError",
    "optimize",
    "read_grasps",
    "AssistSession",
]
