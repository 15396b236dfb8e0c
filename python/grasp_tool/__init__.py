"""grasp-tool: optimal force-closure grasps and live assistance for tele-operated grippers.

The numerical core is C++ (``grasp_tool._core``); this package re-exports it and adds the
pure-Python parts (command line, results, visuals).
"""
from ._core import __version__
from .hull import convex_hull

__all__ = ["__version__", "convex_hull"]
