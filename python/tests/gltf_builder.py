"""A small skinned glTF character written in the tests (no sample models ship in a registry
package): a chain of joints, a skinned mesh, and one animation with LINEAR, STEP and
CUBICSPLINE channels; plus its float64 reference in numpy."""

import json
import struct

import numpy as np
from scipy.spatial.transform import Rotation, Slerp


class Character:
    """The data of the model, in numpy (float64 where the reference computes)."""

    def __init__(self, rng, joints=4, vertices=500, index_type=np.uint8):
        self.joints = joints
        self.parents = [-1] + list(range(joints - 1))  # a chain: j's parent is j - 1
        self.rest_t = rng.normal(size=(joints, 3)).astype(np.float32) * 0.5
        self.rest_t[0] = 0
        self.rest_r = Rotation.random(joints, random_state=3).as_quat().astype(np.float32)
        self.rest_s = np.ones((joints, 3), np.float32)
        self.positions = rng.normal(size=(vertices, 3)).astype(np.float32)
        self.normals = rng.normal(size=(vertices, 3)).astype(np.float32)
        self.normals /= np.linalg.norm(self.normals, axis=1, keepdims=True)
        self.indices = rng.integers(0, joints, size=(vertices, 4)).astype(index_type)
        w = rng.uniform(0, 1, size=(vertices, 4)).astype(np.float32)
        self.weights = (w / w.sum(axis=1, keepdims=True)).astype(np.float32)
        bind_world = self.world(self.local(self.rest_t, self.rest_r, self.rest_s))
        self.inverse_bind = np.linalg.inv(bind_world).astype(np.float32)
        # The animation: joint 1 rotates (LINEAR), joint 2 translates (STEP), joint 0 scales
        # (CUBICSPLINE).
        self.times = np.array([0.0, 0.5, 1.25, 2.0], np.float32)
        self.rot_keys = Rotation.random(4, random_state=11).as_quat().astype(np.float32)
        self.step_keys = rng.normal(size=(4, 3)).astype(np.float32)
        self.scale_keys = rng.uniform(0.7, 1.4, size=(4, 3)).astype(np.float32)
        self.scale_in = rng.normal(size=(4, 3)).astype(np.float32) * 0.2
        self.scale_out = rng.normal(size=(4, 3)).astype(np.float32) * 0.2

    @staticmethod
    def local(t, r, s):
        m = np.zeros((len(t), 4, 4))
        m[:, :3, :3] = Rotation.from_quat(np.asarray(r, np.float64)).as_matrix() * np.asarray(s, np.float64)[:, None, :]
        m[:, :3, 3] = t
        m[:, 3, 3] = 1
        return m

    def world(self, local):
        out = np.empty_like(local)
        for j, p in enumerate(self.parents):
            out[..., j, :, :] = local[..., j, :, :] if p < 0 else out[..., p, :, :] @ local[..., j, :, :]
        return out

    def pose(self, t):
        """The local TRS of every joint at time t (clamped, glTF's rule)."""
        tt, r, s = self.rest_t.astype(np.float64).copy(), self.rest_r.astype(np.float64).copy(), self.rest_s.astype(np.float64).copy()
        c = float(np.clip(t, self.times[0], self.times[-1]))
        times = self.times.astype(np.float64)
        r[1] = Slerp(times, Rotation.from_quat(self.rot_keys.astype(np.float64)))(c).as_quat()
        k = max(0, np.searchsorted(times, c, side="right") - 1)
        tt[2] = self.step_keys[k]
        k = min(max(0, np.searchsorted(times, c, side="right") - 1), len(times) - 2)
        dt = times[k + 1] - times[k]
        u = (c - times[k]) / dt
        h = (2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u, -2 * u**3 + 3 * u**2, u**3 - u**2)
        sk = self.scale_keys.astype(np.float64)
        s[0] = h[0] * sk[k] + dt * h[1] * self.scale_out[k] + h[2] * sk[k + 1] + dt * h[3] * self.scale_in[k + 1]
        return tt, r, s

    def joint_matrices(self, t):
        return self.world(self.local(*self.pose(t))) @ self.inverse_bind.astype(np.float64)

    def skinned(self, t):
        """LBS of the mesh at time t, float64."""
        return lbs(self.joint_matrices(t), self.indices, self.weights, self.positions)

    def glb(self) -> bytes:
        """The model as a GLB file."""
        blob = bytearray()
        views, accessors = [], []

        def add(a, type_, component, target=None, minmax=False):
            a = np.ascontiguousarray(a)
            while len(blob) % 4:
                blob.append(0)
            view = {"buffer": 0, "byteOffset": len(blob), "byteLength": a.nbytes}
            if target:
                view["target"] = target
            blob.extend(a.tobytes())
            views.append(view)
            acc = {"bufferView": len(views) - 1, "componentType": component, "count": len(a), "type": type_}
            if minmax:
                acc["min"] = a.min(axis=0).tolist()
                acc["max"] = a.max(axis=0).tolist()
            accessors.append(acc)
            return len(accessors) - 1

        pos = add(self.positions, "VEC3", 5126, 34962, True)
        nrm = add(self.normals, "VEC3", 5126, 34962)
        jts = add(self.indices, "VEC4", 5121 if self.indices.dtype == np.uint8 else 5123, 34962)
        wts = add(self.weights, "VEC4", 5126, 34962)
        # glTF stores matrices column-major: the transpose's rows.
        ibm = add(np.ascontiguousarray(self.inverse_bind.transpose(0, 2, 1)).reshape(-1, 16), "MAT4", 5126)
        times = add(self.times, "SCALAR", 5126, minmax=True)
        rot = add(self.rot_keys, "VEC4", 5126)
        step = add(self.step_keys, "VEC3", 5126)
        cubic = np.stack([self.scale_in, self.scale_keys, self.scale_out], axis=1).reshape(-1, 3)
        scl = add(cubic, "VEC3", 5126)
        nodes = []
        for j in range(self.joints):
            n = {"name": f"joint{j}", "translation": self.rest_t[j].tolist(), "rotation": self.rest_r[j].tolist()}
            if j + 1 < self.joints:
                n["children"] = [j + 1]
            nodes.append(n)
        nodes.append({"name": "body", "mesh": 0, "skin": 0})
        doc = {
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": [0, self.joints]}],
            "nodes": nodes,
            "meshes": [{"primitives": [{"attributes": {"POSITION": pos, "NORMAL": nrm, "JOINTS_0": jts, "WEIGHTS_0": wts}}]}],
            "skins": [{"joints": list(range(self.joints)), "inverseBindMatrices": ibm}],
            "animations": [
                {
                    "name": "wave",
                    "samplers": [
                        {"input": times, "output": rot, "interpolation": "LINEAR"},
                        {"input": times, "output": step, "interpolation": "STEP"},
                        {"input": times, "output": scl, "interpolation": "CUBICSPLINE"},
                    ],
                    "channels": [
                        {"sampler": 0, "target": {"node": 1, "path": "rotation"}},
                        {"sampler": 1, "target": {"node": 2, "path": "translation"}},
                        {"sampler": 2, "target": {"node": 0, "path": "scale"}},
                    ],
                }
            ],
            "buffers": [{"byteLength": len(blob)}],
            "bufferViews": views,
            "accessors": accessors,
        }
        js = json.dumps(doc).encode()
        js += b" " * (-len(js) % 4)
        while len(blob) % 4:
            blob.append(0)
        total = 12 + 8 + len(js) + 8 + len(blob)
        return (
            struct.pack("<III", 0x46546C67, 2, total)
            + struct.pack("<II", len(js), 0x4E4F534A)
            + js
            + struct.pack("<II", len(blob), 0x004E4942)
            + bytes(blob)
        )


def lbs(joint_matrices, indices, weights, positions):
    """Linear blend skinning in float64: sum_k w_k M[j_k] p / sum_k w_k (einsum over the four
    influences); joint_matrices (..., J, 4, 4) gives (..., V, 3)."""
    m = np.asarray(joint_matrices, np.float64)
    w = np.asarray(weights, np.float64)
    w = w / w.sum(axis=-1, keepdims=True)
    blended = np.einsum("vk,...vkij->...vij", w, m[..., indices.astype(np.int64), :, :])
    p = np.asarray(positions, np.float64)
    return np.einsum("...vij,vj->...vi", blended[..., :3, :3], p) + blended[..., :3, 3]


def dqs(joint_matrices, indices, weights, positions):
    """Dual-quaternion skinning in float64 (rigid joints with a uniform scale): each joint's
    (rotation, translation) as a unit dual quaternion, blended in the hemisphere of the first
    influence, normalised; the vertex scaled first by the weighted mean scale."""
    m = np.asarray(joint_matrices, np.float64)
    s = np.linalg.norm(m[..., :3, :3], axis=-2).mean(axis=-1)  # per joint
    q = Rotation.from_matrix(m[..., :3, :3] / s[..., None, None]).as_quat()  # x, y, z, w
    t = m[..., :3, 3]

    def qmul(a, b):
        ax, ay, az, aw = np.moveaxis(a, -1, 0)
        bx, by, bz, bw = np.moveaxis(b, -1, 0)
        return np.stack(
            [aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz],
            axis=-1,
        )

    dual = 0.5 * qmul(np.concatenate([t, np.zeros(t.shape[:-1] + (1,))], axis=-1), q)
    idx = indices.astype(np.int64)
    w = np.asarray(weights, np.float64)
    w = w / w.sum(axis=-1, keepdims=True)
    qv, dv = q[idx], dual[idx]  # (V, 4 influences, 4)
    sign = np.where((qv * qv[:, :1]).sum(axis=-1) < 0, -1.0, 1.0)
    real = (qv * (w * sign)[..., None]).sum(axis=1)
    du = (dv * (w * sign)[..., None]).sum(axis=1)
    n = np.linalg.norm(real, axis=-1, keepdims=True)
    real, du = real / n, du / n
    scale = (w * s[idx]).sum(axis=1)
    conj = real * np.array([-1, -1, -1, 1])
    trans = 2 * qmul(du, conj)[:, :3]
    p = np.asarray(positions, np.float64) * scale[:, None]
    return Rotation.from_quat(real).apply(p) + trans
