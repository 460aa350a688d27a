"""Configuration and result types of the simulated world."""
from __future__ import annotations

import math

from dataclasses import dataclass, field

import numpy as np

from ur5_block_sorter.camera_model import Intrinsics


@dataclass
class SimConfig:
    """Settings of a SimWorld. Lengths in metres, rates in Hz.

    renderer: "auto" (the EGL plugin when it loads and renders, else the tiny renderer),
    "egl" (EGL or fail) or "tiny" (ER_TINY_RENDERER, CPU only).
    block_meshes: a folder of the 11 classes' STL files (locosim's layout or flat, sim.block_meshes)
    to use instead of the project's own models; checked, and turned into URDFs under
    block_mesh_cache (None: runs/block_mesh_cache), when the world is made.
    block_models_dir: a folder of <class>.urdf already made (sim.block_models.generate with other
    dimensions); None: models/blocks. At most one of the two.
    """

    image_width: int = 1280
    image_height: int = 720
    depth_noise_sigma_m: float = 0.002     # Gaussian sigma on depth (camera z); 0.007 = course value
    renderer: str = "auto"
    shadows: bool = True
    near_m: float = 0.05                   # clipping planes of the render (camera z, metres)
    far_m: float = 6.0
    physics_hz: float = 240.0              # physics steps per second of simulation time
    solver_iterations: int = 50
    # Bullet's friction anchors on the blocks' contacts: a block resting on another does not
    # creep. Without them the contacts' solver error let an awake structure (a bridge on two
    # towers, crowns beside it) turn by 3-4 deg in 10 s while the arm worked beside it.
    block_friction_anchor: bool = True
    with_arm: bool = True                  # load the UR5 + gripper
    ur5_model: str = "course"              # DH set of the arm: "course" or "cb3"
    grasp_constraint: bool = True          # hold a block by a fixed constraint while both pads touch it
    block_meshes: str | None = None
    block_mesh_cache: str | None = None
    block_models_dir: str | None = None
    # Spawner: block centres inside these world ranges, footprints clear of the table edges.
    spawn_x_range_m: tuple[float, float] = (0.05, 0.95)
    # y >= 0.24 and 0.16 m from the base axis: nearer the strip or the axis the planner must lean
    # the tool so far (to keep the gripper off the strip and the elbow off the wall) that it
    # refuses a few poses (bench/motion_bench.py lists them); SPEC asks for reachable spawns.
    spawn_y_range_m: tuple[float, float] = (0.24, 0.75)
    edge_margin_m: float = 0.02            # footprint corners at least this far inside the slab
    base_clearance_m: float = 0.16         # block centres at least this far from the base axis
    min_gap_m: float = 0.03                # preferred gap between footprints ...
    hard_min_gap_m: float = 0.01           # ... never less than this when a scene is crowded
    # Physics steps after spawning: the blocks sink into their contacts and tilt by a few
    # hundredths of a degree over the first ~50 steps, then lie still (or sleep).
    settle_steps: int = 100
    # ... and then more, while a block still moves (tips onto another face), up to this long
    # since the spawn (s of simulated time).
    settle_max_s: float = 3.0

    def __post_init__(self) -> None:
        if self.image_width < 16 or self.image_height < 16:
            raise ValueError(f"image size {self.image_width}x{self.image_height} too small (>= 16)")
        if self.renderer not in ("auto", "egl", "tiny"):
            raise ValueError(f"renderer must be 'auto', 'egl' or 'tiny', got {self.renderer!r}")
        if not self.depth_noise_sigma_m >= 0.0:
            raise ValueError(f"depth_noise_sigma_m must be >= 0, got {self.depth_noise_sigma_m}")
        if not self.physics_hz > 0:
            raise ValueError(f"physics_hz must be > 0, got {self.physics_hz}")
        if not 0.0 <= self.settle_max_s <= 60.0:
            raise ValueError(f"settle_max_s must be in 0 .. 60 s, got {self.settle_max_s}")
        if not 0 < self.near_m < self.far_m:
            raise ValueError("need 0 < near_m < far_m")
        if self.block_meshes and self.block_models_dir:
            raise ValueError("give block_meshes or block_models_dir, not both")


#: BlockState.state, where a block is in the world (not whether it is in its slot):
#: on the table, the strip, the reject tray or in the gripper (its centre above the table top);
IN_PLAY = "in_play"
#: off the table: its centre below the table top (falling, or on the floor at z = 0);
OFF_TABLE = "off_table"
#: lost: past the floor (off its edge or through it), frozen where it was found (sim.world).
LOST = "lost"
BLOCK_STATES: tuple[str, ...] = (IN_PLAY, OFF_TABLE, LOST)


@dataclass
class BlockState:
    """One block as the simulator knows it (ground truth).

    position_m: world frame (3,), centre of the body (not of the studs), metres.
    yaw_rad: angle about world z of the block-local x axis (the long side), radians.
    state: IN_PLAY, OFF_TABLE or LOST (above). A block off the table or lost stays in the
    scene: it is a block not placed, not a broken world.
    orientation_xyzw: the full attitude, world_R_block as a quaternion (x, y, z, w).
    face: the face it rests on, block_pose.face_down of orientation_xyzw ("bottom", "side",
    "top"; "" for a non-finite attitude).
    """

    class_name: str
    position_m: np.ndarray
    yaw_rad: float
    body_id: int
    orientation_xyzw: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    tilt_rad: float = 0.0                  # angle between block z and world z (0 = upright)
    colour_rgba: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    state: str = IN_PLAY
    face: str = "bottom"


@dataclass(frozen=True)
class BlockNews:
    """A block whose BlockState.state changed: its index (ground_truth order) and class, the new
    state, where it was then (world, metres) and when (simulation time, seconds)."""

    index: int
    class_name: str
    state: str
    position_m: tuple[float, float, float]
    time_s: float

    def describe(self) -> str:
        """One line for a log, e.g. "block 3 (X2-Y2-Z2) left the table: at (1.041, 0.082,
        0.019) m, t = 12.30 s"."""
        what = {IN_PLAY: "is back above the table", OFF_TABLE: "left the table",
                LOST: "is lost past the floor (frozen where it is)"}.get(self.state, self.state)
        x, y, z = self.position_m
        return f"block {self.index} ({self.class_name}) {what}: at ({x:.3f}, {y:.3f}, {z:.3f}) m, " \
               f"t = {self.time_s:.2f} s"


@dataclass(frozen=True)
class Knock:
    """A block moved where nothing should move it (ground truth, tests and benchmarks): kind
    "left its slot" (it stood in its class's slot, within 1 cm and 5 deg, resting, not held, and
    left it while nothing held it) or "moved after its release" (it moved over RELEASE_MOVE_M
    in the RELEASE_WATCH_S after the gripper let go of it: dragged by a pad, tipped off an
    edge). Its index and class, when (simulation time, s), how far it then stood from where it
    had been (m, rad), and what touched it (names of the bodies or links)."""

    index: int
    class_name: str
    time_s: float
    moved_m: float
    turned_rad: float
    touching: tuple[str, ...]
    kind: str = "left its slot"

    def describe(self) -> str:
        """E.g. "X2-Y2-Z2 left its slot at t = 34.20 s: 12.5 mm, 3.0 deg from where it stood;
        touching: finger_left, X2-Y2-Z2-FILLET"."""
        by = ", ".join(self.touching) or "nothing"
        where = "from where it stood" if self.kind == "left its slot" else "from where it was let go"
        return (f"{self.class_name} {self.kind} at t = {self.time_s:.2f} s: {1e3 * self.moved_m:.1f} mm, "
                f"{math.degrees(self.turned_rad):.1f} deg {where}; touching: {by}")


@dataclass
class CameraFrame:
    """One capture of the ZED left camera.

    rgb: uint8 (H, W, 3). points_cam: float32 (H, W, 3) in the camera optical frame (x right,
    y down, z forward, metres), NaN where nothing is seen; points_cam[v, u] belongs to pixel
    (u, v). segmentation: int32 (H, W), index into SimWorld.ground_truth() of the block seen at
    each pixel, -1 elsewhere (None from capture(segmentation=False)). intrinsics: the pinhole
    (camera_model.Intrinsics.zed_left of the image size), u = fx x / z + cx,
    v = fy y / z + cy with pixel (u, v) an integer index at the pixel's centre. stamp_s:
    simulation time (s).
    cloud_xyzrgb: float32 (H, W, 4), the same points with the colour packed as PointCloud2's
    rgb float (0x00RRGGBB); points_cam is a view of its first three channels (not contiguous).
    """

    rgb: np.ndarray
    points_cam: np.ndarray
    segmentation: np.ndarray | None
    intrinsics: Intrinsics
    stamp_s: float
    cloud_xyzrgb: np.ndarray | None = None
