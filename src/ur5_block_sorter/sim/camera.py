"""The ZED left camera as a PyBullet pinhole: view/projection matrices, rendering, the cloud.

Optical frame (frames.py): x right, y down, z forward; p_world = R p_cam + t. PyBullet's
OpenGL camera looks along its -z with y up, so its frame is the optical frame turned by pi
about x. With a symmetric frustum the rendered image is the pinhole
u = fx x / z + cx, v = fy y / z + cy with cx = W/2 - 1/2, cy = H/2 - 1/2 when (u, v) are the
integer indices of pixel centres (row 0 at the top); fx = fy = frames.camera_focal_px(W):
camera_model.Intrinsics.zed_left(W, H), the type of the intrinsics here.

Renderers measured here (2 cores, 1280x720, the table scene with 8 blocks and the arm, machine
otherwise loaded): the EGL plugin on Mesa llvmpipe 50-80 ms per getCameraImage (about 20 %
less without the segmentation pass), ER_TINY_RENDERER 500-660 ms (its cost grows with covered
pixels; the floor and table cover most of the image). So "auto" takes EGL and falls back to
the tiny renderer when the plugin does not load. The EGL plugin draws only bodies loaded
after it and ignores the light arguments of getCameraImage.
"""
from __future__ import annotations

import math
import pkgutil

import numpy as np
import pybullet as pb

from ur5_block_sorter.camera_model import Intrinsics

_GL_FROM_OPTICAL = np.diag([1.0, -1.0, -1.0])


def view_matrix(world_R_cam: np.ndarray, world_p_cam: np.ndarray) -> list[float]:
    """PyBullet view matrix (16, column-major) of a camera with optical frame pose (R, t)."""
    cam_R_world = np.linalg.inv(np.asarray(world_R_cam, float))
    gl_R_world = _GL_FROM_OPTICAL @ cam_R_world
    m = np.eye(4)
    m[:3, :3] = gl_R_world
    m[:3, 3] = -gl_R_world @ np.asarray(world_p_cam, float)
    return m.T.reshape(-1).tolist()


def projection_matrix(pin: Intrinsics, near: float, far: float) -> list[float]:
    """OpenGL projection (16, column-major) of the pinhole; the principal point offset from
    the image centre (cx - (W/2 - 1/2)) is honoured."""
    w, h = pin.width, pin.height
    p = np.zeros((4, 4))
    p[0, 0] = 2 * pin.fx / w
    p[1, 1] = 2 * pin.fy / h
    # Principal point: x_ndc = 2 (u + 1/2) / W - 1 for the pixel centre of index u.
    p[0, 2] = -(2 * (pin.cx + 0.5) / w - 1)
    p[1, 2] = (2 * (pin.cy + 0.5) / h - 1)
    p[2, 2] = -(far + near) / (far - near)
    p[2, 3] = -2 * far * near / (far - near)
    p[3, 2] = -1.0
    return p.T.reshape(-1).tolist()


def depth_buffer_to_z(depth: np.ndarray, near: float, far: float) -> np.ndarray:
    """Camera z (metres) from the OpenGL depth buffer values in [0, 1]."""
    d = np.asarray(depth, np.float32)
    return np.float32(far * near) / (np.float32(far) - np.float32(far - near) * d)


class PixelRays:
    """Cached (x/z, y/z) of every pixel centre for un-projecting depth images."""

    def __init__(self, pin: Intrinsics) -> None:
        u = (np.arange(pin.width, dtype=np.float32) - pin.cx) / pin.fx
        v = (np.arange(pin.height, dtype=np.float32) - pin.cy) / pin.fy
        self.xz = np.broadcast_to(u[None, :], (pin.height, pin.width))
        self.yz = np.broadcast_to(v[:, None], (pin.height, pin.width))

    def points(self, z: np.ndarray) -> np.ndarray:
        """(H, W, 3) float32 optical-frame points from camera z (H, W) (NaN stays NaN)."""
        z = z.astype(np.float32, copy=False)
        out = np.empty(z.shape + (3,), np.float32)
        np.multiply(self.xz, z, out=out[..., 0])
        np.multiply(self.yz, z, out=out[..., 1])
        out[..., 2] = z
        return out


def small_rotation(axis_angle: np.ndarray) -> np.ndarray:
    """Rotation matrix of a rotation vector (radians), Rodrigues."""
    v = np.asarray(axis_angle, float)
    theta = float(np.linalg.norm(v))
    if theta < 1e-12:
        return np.eye(3)
    k = v / theta
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(theta) * kx + (1 - math.cos(theta)) * kx @ kx


class Renderer:
    """Chooses and holds the PyBullet renderer of one physics client.

    "egl": the eglRenderer plugin (ER_BULLET_HARDWARE_OPENGL, software GL here); "tiny":
    ER_TINY_RENDERER; "auto": EGL when the plugin loads and a probe render works, else tiny.
    """

    def __init__(self, client: int, choice: str = "auto") -> None:
        self.client = client
        self.plugin_id = -1
        self.name = "tiny"
        self.reason = ""
        if choice in ("auto", "egl"):
            try:
                self._load_egl()
                self.name = "egl"
            except RuntimeError as exc:
                if choice == "egl":
                    raise
                self.reason = str(exc)

    def _load_egl(self) -> None:
        loader = pkgutil.get_loader("eglRenderer")
        if loader is None:
            raise RuntimeError("the eglRenderer plugin is not installed with pybullet")
        pid = pb.loadPlugin(loader.get_filename(), "_eglRendererPlugin", physicsClientId=self.client)
        if pid < 0:
            raise RuntimeError("pybullet could not load the eglRenderer plugin (no EGL?)")
        self.plugin_id = pid
        # Probe: a tiny render must come back with the right shape.
        out = pb.getCameraImage(8, 8, renderer=pb.ER_BULLET_HARDWARE_OPENGL, physicsClientId=self.client)
        if out[0] != 8 or out[1] != 8:
            self.close()
            raise RuntimeError("the EGL renderer's probe image came back malformed")

    @property
    def flag(self) -> int:
        return pb.ER_BULLET_HARDWARE_OPENGL if self.name == "egl" else pb.ER_TINY_RENDERER

    def close(self) -> None:
        if self.plugin_id >= 0:
            try:
                pb.unloadPlugin(self.plugin_id, physicsClientId=self.client)
            except pb.error:
                pass
            self.plugin_id = -1
