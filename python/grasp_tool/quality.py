"""Grasp wrench spaces, force closure, quality measures, Jacobians and ellipsoids."""


def grasp_quality(*args, **kwargs):
    raise NotImplementedError("grasp_quality lands with issue 3")


def evaluate_grasps(*args, **kwargs):
    raise NotImplementedError("evaluate_grasps lands with issue 3")


def grasp_matrix(*args, **kwargs):
    raise NotImplementedError("grasp_matrix lands with issue 3")


def ellipsoids(*args, **kwargs):
    raise NotImplementedError("ellipsoids lands with issue 3")
