"""Inverse and forward kinematics of the Fetch arm on a kinematics-only pybullet client.

The simulated robot must never be teleported to try a solution (that would move the arm and reopen
the fingers mid-grasp), so :class:`Kinematics` loads the same URDF into its own DIRECT client, with no
gravity and no stepping, and moves that copy with ``resetJointState`` only.

Solving: pybullet's ``calculateInverseKinematics`` is centimetres off in one call, and iterating it
(reset to its answer, call again) converged on fewer than half of the table-top poses we tried: it
spends the torso and finger joints on the error and ignores the arm's limits. Here the iteration is a
damped least-squares step on the seven arm columns of pybullet's own Jacobian
(``calculateJacobian``), with a null-space pull away from the joint limits, followed each time by
``resetJointState`` and a forward-kinematics check: the torso stays at its height, limits are clamped
on every step, and it converges to under 0.2 mm and 0.1 degree in about 10 to 30 iterations (a few
milliseconds). Poses it cannot reach from the seed are retried from a fixed list of other seeds, then
from seeded random ones (:meth:`Kinematics.reseed`).

The same client holds the collision checks of :mod:`sim.collision` (the table, the objects' own
shapes and a held object mirrored beside the robot), which the planner in :mod:`sim.planning` uses; the
robot is loaded with self-collision on, and its link meshes are simplified convex hulls
(:func:`collision_only_urdf`).

All poses are those of ``gripper_link`` in the robot's base frame (the model's root, ``base0``,
coincides with ``base_link``).
"""

from __future__ import annotations

import itertools
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NamedTuple, Sequence

import numpy as np
import pybullet as pb

from pbd.atomic import atomic_write_text
from pbd.geometry import rotation_angle_rad
from sim.fetch_model import ARM_JOINTS, GRIPPER_LINK, TORSO_JOINT, fetch_urdf_path

POSITION_TOLERANCE_M = 0.001
"""A solution is accepted when the gripper_link is this close to the target..."""
ANGLE_TOLERANCE_RAD = np.radians(1.0)
"""...and its rotation this close (angle of the relative rotation)."""
_CONVERGED_M = 2e-4
_CONVERGED_RAD = np.radians(0.1)
"""The iteration goes on to these tighter figures, which cost only a couple more steps."""
_MAX_ITERATIONS = 60
_MAX_STEP_RAD = 0.25
_DAMPING = 1e-2
_RANDOM_RESTARTS = 6
_SOLUTION_STARTS = 9
"""Starts that :meth:`Kinematics.solutions` tries before it settles for the solutions it has."""
_STALL_AFTER = 16
"""A start still more than a centimetre off after this many steps, and not gaining, is given up."""
_CENTRING_GAIN = 0.1
"""Strength of the null-space pull away from joint limits (cubic, so it acts mostly near them)."""

STOW_Q: tuple[float, ...] = (1.32, 1.40, -0.20, 1.72, 0.0, 1.66, 0.0)
"""The Fetch's tucked arm (the real robot's 'tuck' pose): inside the base footprint, clear of tables."""
READY_Q: tuple[float, ...] = (0.0, -1.04, 0.0, 0.99, 0.0, 1.62, 0.0)
"""Elbow up, hand pointing down 1.1 m high at x = 0.65 m: above anything on a table in front of the
robot; travel moves that would dip into the table go through it."""
UNTUCK_Q: tuple[float, ...] = (1.32, -1.0, -0.2, 1.0, 0.0, 0.8, 0.0)
"""The arm raised beside the robot (shoulder still turned to the left): between STOW_Q and READY_Q the
hand stays out of the space above the table."""
_SEEDS: tuple[tuple[float, ...], ...] = (
    READY_Q,
    (0.0, -0.4, 0.0, 1.4, 0.0, 1.6, 0.0),  # hand above the table, pointing down
    (0.0, -0.2, 0.0, 0.6, 0.0, 1.2, 0.0),  # reaching forward and down
    (0.0, 0.2, 0.0, 1.0, 0.0, 0.3, 0.0),  # low and forward: side approaches
    (0.8, -0.5, 0.0, 1.6, 0.0, 0.6, 0.0),  # to the left
    (-0.8, -0.5, 0.0, 1.6, 0.0, 0.6, 0.0),  # to the right
    (0.0, -0.6, 1.6, 1.6, -1.6, 1.2, 0.0),  # rolled: hand turned about the forearm
)


class Pose(NamedTuple):
    """A gripper_link pose in the base frame."""

    position_m: np.ndarray
    """(3,) origin of gripper_link."""
    rotation: np.ndarray
    """(3, 3) rotation; columns are the approach, closing and binormal axes."""


def pose_error(a: Pose, b: Pose) -> tuple[float, float]:
    """(distance in m, angle in rad) between two poses."""
    return float(np.linalg.norm(a.position_m - b.position_m)), rotation_angle_rad(a.rotation.T @ b.rotation)


def _rotation_vector(r: np.ndarray) -> np.ndarray:
    """Axis times angle of a rotation matrix (the orientation error the iteration drives to zero)."""
    angle = rotation_angle_rad(r)
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if angle < 1e-6:
        return axis / 2.0
    if np.pi - angle < 1e-4:  # half a turn: the axis is the column of r + I with the largest norm
        m = r + np.eye(3)
        col = m[:, int(np.argmax(np.linalg.norm(m, axis=0)))]
        return angle * col / np.linalg.norm(col)
    return angle * axis / (2.0 * np.sin(angle))


class Kinematics:
    """IK and FK of the arm at a fixed torso height, on a private DIRECT client.

    Use as a context manager, or call :meth:`close`. Joint vectors are the seven ``ARM_JOINTS`` in order.
    """

    def __init__(self, torso_m: float, urdf_path: str | Path | None = None, seed: int = 0):
        self.torso_m = float(torso_m)
        self.client = pb.connect(pb.DIRECT)
        self.body = pb.loadURDF(str(collision_only_urdf(urdf_path or fetch_urdf_path())), useFixedBase=True,
                                flags=pb.URDF_USE_SELF_COLLISION | pb.URDF_USE_SELF_COLLISION_EXCLUDE_ALL_PARENTS,
                                physicsClientId=self.client)
        self._names_by_index: dict[int, str] | None = None
        infos = [pb.getJointInfo(self.body, j, physicsClientId=self.client) for j in range(self._num_joints())]
        index = {info[1].decode(): info[0] for info in infos}
        links = {info[12].decode(): info[0] for info in infos}
        self._arm = [index[name] for name in ARM_JOINTS]
        self._ee = links[GRIPPER_LINK]
        self._movable = [info[0] for info in infos if info[2] != pb.JOINT_FIXED]
        self._columns = [self._movable.index(j) for j in self._arm]
        lower = np.array([infos[j][8] for j in self._arm])
        upper = np.array([infos[j][9] for j in self._arm])
        self.continuous = upper < lower
        """Joints without limits (the three roll joints)."""
        self.lower = np.where(self.continuous, -np.inf, lower)
        self.upper = np.where(self.continuous, np.inf, upper)
        pb.resetJointState(self.body, index[TORSO_JOINT], self.torso_m, physicsClientId=self.client)
        self._rng = np.random.default_rng(seed)
        first_arm_link = self._arm[0]
        self._link_names = {info[0]: info[12].decode() for info in infos if info[0] >= first_arm_link
                            and _descends_from(infos, info[0], first_arm_link)}
        """Links moved by the arm (checked for collisions), by index."""
        self._reach = self._measure_reach(links)

    def reseed(self, seed: int) -> None:
        """Restart the generator of the random IK restarts, so a solve does not depend on earlier ones."""
        self._rng = np.random.default_rng(seed)

    def __enter__(self) -> "Kinematics":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self.client is not None and pb.isConnected(self.client):
            pb.disconnect(self.client)
        self.client = None

    def forward(self, q: Sequence[float]) -> Pose:
        """The gripper_link pose at arm joints ``q``."""
        self._set(np.asarray(q, dtype=float))
        return self._pose()

    def within_reach(self, position_m: Sequence[float], rotation: np.ndarray) -> bool:
        """A quick necessary test: whether the wrist point of the pose is no farther from the shoulder
        than the stretched upper arm and forearm (``solve`` takes 20 to 100 ms to give up otherwise)."""
        shoulder_z, offset_m, wrist_back_m, arm_m = self._reach
        wrist = np.asarray(position_m, dtype=float) - wrist_back_m * np.asarray(rotation, dtype=float)[:, 0]
        radial = np.hypot(wrist[0] - self._pan_xy[0], wrist[1] - self._pan_xy[1])
        return float(np.hypot(max(radial - offset_m, 0.0), wrist[2] - shoulder_z)) <= arm_m + 0.002

    def _measure_reach(self, links: dict[str, int]) -> tuple[float, float, float, float]:
        """(shoulder-lift height, its distance from the pan axis, wrist-flex axis to gripper_link origin,
        shoulder-lift to wrist-flex axis with the arm straight), from the model at zero joint angles."""
        self._set(np.zeros(len(self._arm)))

        def origin(name: str) -> np.ndarray:
            state = pb.getLinkState(self.body, links[name], computeForwardKinematics=True, physicsClientId=self.client)
            return np.array(state[4])

        pan, lift, wrist, hand = (
            origin(name) for name in ("shoulder_pan_link", "shoulder_lift_link", "wrist_flex_link", GRIPPER_LINK)
        )
        self._pan_xy = pan[:2]
        offset = float(np.hypot(*(lift[:2] - pan[:2])))
        return float(lift[2]), offset, float(np.linalg.norm(hand - wrist)), float(np.linalg.norm(wrist - lift))

    def solve(
        self, position_m: Sequence[float], rotation: np.ndarray, seed: Sequence[float] | None = None,
        restarts: bool = True, centring: bool = True,
    ) -> np.ndarray | None:
        """Arm joints putting gripper_link at the pose (within 1 mm and 1 degree), or None.

        The first attempt starts from ``seed`` (default :data:`READY_Q`), so consecutive solves along a
        path stay on one branch; with ``restarts`` the fixed seeds and then seeded random ones follow.
        Continuous joints come back within half a turn of the seed. Without ``centring`` the null-space
        pull away from the joint limits is left out: the answer is then the solution nearest the seed
        (a tracking step), which near a limit can be tenths of a radian closer than the centred one.
        """
        target = Pose(np.asarray(position_m, dtype=float), np.asarray(rotation, dtype=float))
        if not self.within_reach(target.position_m, target.rotation):
            return None
        first = np.asarray(READY_Q if seed is None else seed, dtype=float)
        q = self._iterate(target, first, centring)
        if q is not None or not restarts:
            return q
        for start in self._restart_seeds():
            q = self._iterate(target, start, centring)
            if q is not None:
                return _unwrap_towards(q, first, self.continuous)
        return None

    def solutions(self, position_m: Sequence[float], rotation: np.ndarray, max_count: int = 3,
                  distinct_rad: float = 0.3):
        """Up to ``max_count`` different solutions for the pose (no two closer than ``distinct_rad`` in
        every joint), found from READY_Q, then the fixed seeds, then seeded random ones; a generator,
        so a caller that is happy with the first pays for one solve only."""
        target = Pose(np.asarray(position_m, dtype=float), np.asarray(rotation, dtype=float))
        if not self.within_reach(target.position_m, target.rotation):
            return
        found: list[np.ndarray] = []
        for start in itertools.islice(self._restart_seeds(), _SOLUTION_STARTS):
            q = self._iterate(target, start)
            if q is None:
                continue
            q = _unwrap_towards(q, np.array(READY_Q), self.continuous)
            if all(np.abs(q - other).max() > distinct_rad for other in found):
                found.append(q)
                yield q
                if len(found) >= max_count:
                    return

    def _restart_seeds(self):
        yield from (np.array(s) for s in _SEEDS)
        low = np.where(self.continuous, -np.pi, self.lower)
        high = np.where(self.continuous, np.pi, self.upper)
        for _ in range(_RANDOM_RESTARTS):
            yield self._rng.uniform(low, high)

    def _iterate(self, target: Pose, start: np.ndarray, centring: bool = True) -> np.ndarray | None:
        q = np.clip(start, self.lower, self.upper)
        self._set(q)
        zeros = [0.0] * len(self._movable)
        history: list[float] = []
        for iteration in range(_MAX_ITERATIONS):
            pose = self._pose()
            turn = _rotation_vector(target.rotation @ pose.rotation.T)
            error = np.concatenate([target.position_m - pose.position_m, turn])
            distance, angle = np.linalg.norm(error[:3]), np.linalg.norm(error[3:])
            if distance < _CONVERGED_M and angle < _CONVERGED_RAD:
                break
            history.append(distance + 0.1 * angle)  # metres, with 0.1 m per radian
            if iteration >= _STALL_AFTER and history[-1] > 0.01 and history[-1] > 0.9 * history[-_STALL_AFTER // 2]:
                return None  # stuck against a limit, far from the target: not worth the remaining steps
            full = [s[0] for s in pb.getJointStates(self.body, self._movable, physicsClientId=self.client)]
            linear, angular = pb.calculateJacobian(
                self.body, self._ee, [0.0, 0.0, 0.0], full, zeros, zeros, physicsClientId=self.client
            )
            jac = np.vstack([np.asarray(linear), np.asarray(angular)])[:, self._columns]
            pseudo = jac.T @ np.linalg.inv(jac @ jac.T + _DAMPING**2 * np.eye(6))
            step = pseudo @ error
            if centring:
                step = step + (np.eye(len(q)) - pseudo @ jac) @ self._centring(q)
            largest = np.abs(step).max()
            if largest > _MAX_STEP_RAD:
                step *= _MAX_STEP_RAD / largest
            q = np.clip(q + step, self.lower, self.upper)
            self._set(q)
        distance, angle = pose_error(self._pose(), target)
        if distance < POSITION_TOLERANCE_M and angle < ANGLE_TOLERANCE_RAD:
            return _unwrap_towards(q, start, self.continuous)
        return None

    def _centring(self, q: np.ndarray) -> np.ndarray:
        """Null-space step pushing limited joints away from their limits (zero in mid-range)."""
        step = np.zeros_like(q)
        limited = ~self.continuous
        middle = (self.lower[limited] + self.upper[limited]) / 2
        half = (self.upper[limited] - self.lower[limited]) / 2
        offset = (q[limited] - middle) / half  # -1 .. 1
        step[limited] = -_CENTRING_GAIN * half * offset**3
        return step

    def link_names(self) -> dict[int, str]:
        """Every link of the model by pybullet index (-1: the root)."""
        if self._names_by_index is None:
            infos = [pb.getJointInfo(self.body, j, physicsClientId=self.client) for j in range(self._num_joints())]
            self._names_by_index = {-1: "base0", **{info[0]: info[12].decode() for info in infos}}
        return self._names_by_index

    def arm_link_indices(self) -> list[int]:
        """The links moved by the arm (shoulder onwards, hand and fingers)."""
        return sorted(self._link_names)

    def set_joints(self, q: np.ndarray) -> None:
        """Put the copy's arm at ``q`` (for collision checks)."""
        self._set(q)

    def current_pose(self) -> Pose:
        """The gripper_link pose of the copy as it stands."""
        return self._pose()

    def _set(self, q: np.ndarray) -> None:
        pb.resetJointStatesMultiDof(self.body, self._arm, [[float(v)] for v in q], physicsClientId=self.client)

    def _pose(self) -> Pose:
        state = pb.getLinkState(self.body, self._ee, computeForwardKinematics=True, physicsClientId=self.client)
        rotation = np.array(pb.getMatrixFromQuaternion(state[5])).reshape(3, 3)
        return Pose(np.array(state[4]), rotation)

    def _num_joints(self) -> int:
        return pb.getNumJoints(self.body, physicsClientId=self.client)


def collision_only_urdf(path: str | Path) -> Path:
    """A copy of the URDF at ``path`` without its visual meshes and with each collision mesh replaced by
    a simplified convex hull (:func:`simplified_hull_obj`), beside it (built once). The kinematics copy
    never renders, and skipping the visual meshes cuts its load from about 0.5 s to 0.06 s; pybullet
    keeps every vertex of an STL (three per triangle) in the hull it tests, so a check of the wrist
    against a box took 0.3 ms with the original meshes."""
    path = Path(path)
    out = path.with_name(path.stem + f"-collision{_HULL_VERSION}.urdf")
    if not out.exists() or out.stat().st_mtime < path.stat().st_mtime:
        robot = ET.fromstring(path.read_text())
        for link in robot.iter("link"):
            for visual in link.findall("visual"):
                link.remove(visual)
            for mesh in link.iter("mesh"):
                source = Path(mesh.get("filename", ""))
                if source.suffix.lower() == ".stl" and source.exists():
                    mesh.set("filename", str(simplified_hull_obj(source, out.parent)))
        atomic_write_text(out, ET.tostring(robot, encoding="unicode"))
    return out


_HULL_VERSION = "-hull1"
HULL_VERTICES = 48
"""Most vertices kept in a robot link's collision hull."""
HULL_INFLATE_M = 0.003
"""The simplified hull is pushed out this far, so it still covers the mesh it stands for."""


def simplified_hull_obj(stl: Path, folder: Path) -> Path:
    """An OBJ in ``folder`` holding the convex hull of the binary or ASCII STL ``stl``, with at most
    HULL_VERTICES vertices (farthest-point picks among the hull's, so the extremes stay) pushed out by
    HULL_INFLATE_M along their direction from the centre."""
    from scipy.spatial import ConvexHull  # lazy: only when the cached model is (re)built

    out = folder / f"{stl.stem}{_HULL_VERSION}.obj"
    if out.exists():
        return out
    points = _stl_vertices(stl)
    hull = points[ConvexHull(points).vertices]
    centre = hull.mean(axis=0)
    chosen = [int(np.argmax(np.linalg.norm(hull - centre, axis=1)))]
    distance = np.linalg.norm(hull - hull[chosen[0]], axis=1)
    while len(chosen) < min(HULL_VERTICES, len(hull)):
        chosen.append(int(np.argmax(distance)))
        distance = np.minimum(distance, np.linalg.norm(hull - hull[chosen[-1]], axis=1))
    kept = hull[chosen]
    direction = kept - centre
    kept = kept + HULL_INFLATE_M * direction / np.maximum(np.linalg.norm(direction, axis=1, keepdims=True), 1e-9)
    faces = ConvexHull(kept).simplices
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in kept] + [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces]
    atomic_write_text(out, "\n".join(lines) + "\n")
    return out


def _stl_vertices(path: Path) -> np.ndarray:
    data = path.read_bytes()
    if data[:5] == b"solid" and b"facet" in data[:512]:
        rows = [line.split()[1:4] for line in data.decode(errors="replace").splitlines() if line.strip().startswith("vertex")]
        return np.array(rows, dtype=float)
    count = int(np.frombuffer(data[80:84], dtype="<u4")[0])
    records = np.frombuffer(data[84:84 + 50 * count], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    return records["v"].reshape(-1, 3).astype(float)


def _descends_from(infos: list, link: int, ancestor: int) -> bool:
    """Whether ``link`` is ``ancestor`` or below it in the kinematic tree (getJointInfo rows)."""
    while link >= 0:
        if link == ancestor:
            return True
        link = infos[link][16]
    return False


def _unwrap_towards(q: np.ndarray, reference: np.ndarray, continuous: np.ndarray) -> np.ndarray:
    """``q`` with each continuous joint moved by whole turns to lie within half a turn of ``reference``."""
    q = q.copy()
    turns = np.round((q - reference) / (2 * np.pi))
    q[continuous] -= 2 * np.pi * turns[continuous]
    return q
