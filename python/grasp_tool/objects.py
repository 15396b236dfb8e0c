"""Objects: meshes loaded through assimp, mass properties, surface samples, built-ins."""


class MeshError(ValueError):
    """A mesh file could not be loaded; the message names the file and the problem."""


def load_object(*args, **kwargs):
    raise NotImplementedError("load_object lands with issue 4")


def builtin_objects():
    raise NotImplementedError("builtin_objects lands with issue 4")
