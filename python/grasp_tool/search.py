"""Optimal grasp search: the Grasp Generation List and the genetic algorithms."""


def optimize(*args, **kwargs):
    raise NotImplementedError("optimize lands with issue 5")
