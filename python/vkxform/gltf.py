"""glTF characters as vkxform's types and numpy arrays: ``vkxform.gltf.load(path)``.

The library's loader reads the scene (the default one, else the first): every skinned and
rigid mesh instance, merged into one mesh with one skin (a rigid mesh follows its node with
weight 1); the skeleton of every node those need; every animation as a :class:`vkxform.Clip`.
Skinned vertices are ``sum_j w_j * jointWorld_j * inverseBind_j * v`` (the skinned mesh node's
own transform is ignored, as the specification says)::

    import vkxform, numpy as np
    model = vkxform.gltf.load("character.glb")
    gpu = vkxform.Gpu()
    skin = gpu.upload_skin(model.skeleton, model.skin, model.mesh)
    clip = gpu.upload_clip(model.clip("Walk"))
    frames = gpu.evaluate_clip(clip, skin, np.linspace(0, clip.end, 30))   # (30, V, 3)

Unsupported features (morph targets, more than four influences, geometry extensions, ...)
raise ``UnsupportedError``; ``load(path, ignore_unsupported=True)`` skips them and lists them
in ``Model.ignored``. A file that is not valid glTF raises ``FileFormatError`` naming it.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, Dict, List, Tuple, Union

import numpy as np

from . import _vkxform
from ._vkxform import Clip, Skeleton, Skin, SkinnedMesh

__all__ = ["Model", "load"]


@dataclass(frozen=True)
class Model:
    """A loaded glTF character. Pickles (every part does)."""

    #: The file it was loaded from.
    path: str
    #: The joints (nodes) the skins need, with the nodes' names.
    skeleton: Skeleton
    #: The rest pose of every joint: translations (J, 3), rotations (J, 4) x, y, z, w, scales (J, 3).
    rest: Tuple[np.ndarray, np.ndarray, np.ndarray]
    #: The glTF node of each joint.
    nodes: np.ndarray
    #: The merged skin (skin joint k is skeleton joint ``skin.joints[k]``).
    skin: Skin
    #: The merged mesh in its bind pose (positions, normals, joint indices, weights).
    mesh: SkinnedMesh
    #: Every animation, in file order.
    clips: List[Clip]
    #: What ``ignore_unsupported=True`` skipped.
    ignored: List[str] = field(default_factory=list)
    #: Counts: nodes, meshes, primitives, skins, joints, skinned_vertices, rigid_vertices.
    summary: Dict[str, int] = field(default_factory=dict)

    def clip(self, which: Union[str, int]) -> Clip:
        """The clip named ``which``, or the one at index ``which``."""
        for c in self.clips:
            if c.name == which:
                return c
        if isinstance(which, int) or (isinstance(which, str) and which.isdigit()):
            i = int(which)
            if 0 <= i < len(self.clips):
                return self.clips[i]
        names = [c.name for c in self.clips]
        raise KeyError(f"no clip {which!r} in {self.path} (clips: {names})")

    @property
    def rest_matrices(self) -> np.ndarray:
        """The rest pose as local (J, 4, 4) matrices T R S, used as ``M @ p``."""
        from scipy.spatial.transform import Rotation  # noqa: PLC0415 (optional dependency)

        t, r, s = self.rest
        m = np.zeros((len(t), 4, 4))
        m[:, :3, :3] = Rotation.from_quat(r.astype(np.float64)).as_matrix() * s[:, None, :]
        m[:, :3, 3] = t
        m[:, 3, 3] = 1.0
        return m


def load(path: Union[str, "os.PathLike[str]"], ignore_unsupported: bool = False) -> Model:
    """Loads a ``.glb`` or ``.gltf`` file (external buffers relative to it, inside its folder)."""
    d: Dict[str, Any] = _vkxform.load_gltf(os.fspath(path), ignore_unsupported)
    return Model(
        path=str(d["path"]),
        skeleton=d["skeleton"],
        rest=tuple(d["rest"]),
        nodes=d["nodes"],
        skin=d["skin"],
        mesh=d["mesh"],
        clips=list(d["clips"]),
        ignored=list(d["ignored"]),
        summary=dict(d["summary"]),
    )
