"""Collision checking on the real geometry, in the kinematics copy's client (nothing moves in the world).

:class:`CollisionScene` mirrors the world into the :class:`sim.kinematics.Kinematics` client: the
table (top and pedestal) and every object with its own collision shapes (boxes, cylinders, spheres,
capsules, and meshes by file and scale, as pybullet itself holds them), copied from
``getCollisionShapeData``; a held object's shapes ride along with the hand. A configuration is valid
when

- no arm link (shoulder onwards, hand and fingers) comes closer than the margin to an obstacle;
- the held object comes no closer than the margin to an obstacle, nor touches the robot's body
  (base, torso, head) or arm links above the wrist;
- the arm does not touch the robot itself (the forearm, wrist, hand and fingers against the base,
  torso, head and upper arm), counting only pairs that are apart in the tucked pose.

Every check is pybullet's own collision pass or closest-point query between convex shapes (or a
static concave mesh), so what is tested is what the simulator would collide.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Mapping, Sequence

import numpy as np
import pybullet as pb

from pbd.geometry import quaternion_from_matrix
from sim.fetch_model import FINGER_JOINTS, FINGER_LINKS, FINGER_TRAVEL_M
from sim.kinematics import STOW_Q, Kinematics, Pose

_HELD_CLEAR_OF = ("base_link", "torso_lift_link", "head_pan_link", "head_tilt_link", "shoulder_pan_link",
                  "shoulder_lift_link", "upperarm_roll_link", "elbow_flex_link", "forearm_roll_link")
"""Robot links a held object must not touch (it may touch the hand and fingers that hold it)."""
SELF_MARGIN_M = 0.005
"""Robot link pairs nearer than this in the tucked pose are never checked against each other."""
_FINGER_CHILD = dict(zip(FINGER_JOINTS, FINGER_LINKS))
"""In pybullet a joint's index is its child link's."""
_HAND_LINKS = ("gripper_link", "r_gripper_finger_link", "l_gripper_finger_link", "wrist_roll_link")


Builders = Mapping[int, Callable[[int], int]] | None
"""Builders of world bodies by body id (see :func:`copy_body`)."""


@dataclass
class Obstacle:
    """One mirrored world body in the kinematics client."""

    world_body: int
    body: int
    name: str


@dataclass
class CollisionScene:
    """Obstacles and an attached held object in ``kinematics``' client; see the module docstring."""

    kinematics: Kinematics
    obstacles: list[Obstacle] = field(default_factory=list)
    held: int | None = None
    """Mirror of the held object, or None."""
    held_in_hand: Pose | None = None
    """Its pose in the gripper_link frame."""

    def __post_init__(self) -> None:
        kin = self.kinematics
        names = {name: index for index, name in kin.link_names().items()}
        self.link_names = kin.link_names()
        self.held_clear_of = {names[n] for n in _HELD_CLEAR_OF if n in names}
        self.arm_links = set(kin.arm_link_indices())
        self.hand_links = {names[n] for n in _HAND_LINKS if n in names}
        self._finger_links = [names[_FINGER_CHILD[name]] for name in FINGER_JOINTS]
        self._palm = names["gripper_link"]
        self.set_fingers(FINGER_TRAVEL_M)  # an empty hand travels and approaches open
        kin.set_joints(np.array(STOW_Q))
        pb.performCollisionDetection(physicsClientId=kin.client)
        self.ignored_self_pairs = set()
        """Link pairs of the robot that touch in the tucked pose (their meshes overlap by design):
        never checked."""
        for pt in pb.getContactPoints(bodyA=kin.body, bodyB=kin.body, physicsClientId=kin.client):
            if pt[8] < SELF_MARGIN_M:
                pb.setCollisionFilterPair(kin.body, kin.body, pt[3], pt[4], 0, physicsClientId=kin.client)
                self.ignored_self_pairs.add((min(pt[3], pt[4]), max(pt[3], pt[4])))

    @property
    def client(self) -> int:
        return self.kinematics.client

    # ----- the world's copy -----
    def sync(self, world_bodies: Sequence[tuple[int, str]], world_client: int, builders: Builders = None) -> None:
        """Replace the obstacles with copies of ``world_bodies`` ((body id, name) in ``world_client``),
        at their current poses. ``builders``: for bodies made by a builder (compound and user objects,
        whose meshes pybullet cannot name), that builder, which makes the copy."""
        for obstacle in self.obstacles:
            pb.removeBody(obstacle.body, physicsClientId=self.client)
        self.obstacles = [Obstacle(b, copy_body(world_client, b, self.client, builder=(builders or {}).get(b)), name)
                          for b, name in world_bodies]
        for obstacle in self.obstacles:  # out of the collision pass (self-collision only): queried directly
            for link in range(-1, pb.getNumJoints(obstacle.body, physicsClientId=self.client)):
                pb.setCollisionFilterGroupMask(obstacle.body, link, 0, 0, physicsClientId=self.client)

    def set_fingers(self, opening_m: float) -> None:
        """Put each finger of the copy ``opening_m`` from the middle (0 closed, FINGER_TRAVEL_M open)."""
        for link in self._finger_links:
            pb.resetJointState(self.kinematics.body, link, float(opening_m), physicsClientId=self.client)

    def finger_opening_m(self) -> float:
        """Each finger's opening in the copy now (the mean of both), as :meth:`set_fingers` takes it."""
        return float(np.mean([pb.getJointState(self.kinematics.body, link, physicsClientId=self.client)[0]
                              for link in self._finger_links]))

    def attach(self, world_body: int | None, world_client: int, hand: Pose | None = None,
               builder: Callable[[int], int] | None = None, finger_m: float | None = None) -> None:
        """Carry a copy of ``world_body`` in the hand (``hand``: the gripper_link pose in the world now),
        or nothing (None). ``finger_m``: each finger's opening while it holds (default: open)."""
        if self.held is not None:
            pb.removeBody(self.held, physicsClientId=self.client)
            self.held, self.held_in_hand = None, None
        if world_body is None or hand is None:
            self.set_fingers(FINGER_TRAVEL_M)
            return
        self.set_fingers(FINGER_TRAVEL_M if finger_m is None else finger_m)
        self.held = copy_body(world_client, world_body, self.client, mass_kg=1.0, builder=builder)
        for link in range(-1, pb.getNumJoints(self.held, physicsClientId=self.client)):
            for hand_link in self.hand_links:
                pb.setCollisionFilterPair(self.held, self.kinematics.body, link, hand_link, 0,
                                          physicsClientId=self.client)
        position, orientation = pb.getBasePositionAndOrientation(world_body, physicsClientId=world_client)
        rotation = np.array(pb.getMatrixFromQuaternion(orientation)).reshape(3, 3)
        self.held_in_hand = Pose(hand.rotation.T @ (np.asarray(position) - hand.position_m), hand.rotation.T @ rotation)

    def index_of(self, world_body: int) -> int | None:
        for i, obstacle in enumerate(self.obstacles):
            if obstacle.world_body == world_body:
                return i
        return None

    # ----- checks -----
    def contacts(self, q: Sequence[float], margin_m: float, ignore: Sequence[int] = (),
                 first_only: bool = False, with_held: bool = True,
                 fingers_free: bool = False, palm_depth_m: float = 0.0) -> list[tuple[str, str]]:
        """(what, with what) pairs closer than ``margin_m`` at arm joints ``q``; obstacles whose world
        body is in ``ignore`` are skipped. The robot against itself and a held object against the
        robot count when they touch: one collision pass of pybullet over the copy gives those. The arm
        and the held object against the obstacles are closest-point queries up to the margin (the
        collision pass reports touching pairs only). ``with_held=False`` leaves the held object out;
        ``fingers_free`` leaves out the two fingers against the obstacles (not against the robot);
        with ``palm_depth_m`` the palm (gripper_link) counts against them only when it sinks deeper
        than that into one."""
        kin = self.kinematics
        kin.set_joints(np.asarray(q, dtype=float))
        held = self._place_held() if with_held else None
        pb.performCollisionDetection(physicsClientId=self.client)
        found: list[tuple[str, str]] = []
        for pt in pb.getContactPoints(bodyA=kin.body, bodyB=kin.body, physicsClientId=self.client):
            pair = (min(pt[3], pt[4]), max(pt[3], pt[4]))
            if pt[8] < 0.0 and pair not in self.ignored_self_pairs:
                found.append((self.link_names[pt[3]], self.link_names[pt[4]]))
                if first_only:
                    return found
        if held is not None:
            for pt in pb.getContactPoints(bodyA=held, bodyB=kin.body, physicsClientId=self.client):
                if pt[8] < 0.0 and pt[4] in self.held_clear_of:
                    found.append(("held object", self.link_names[pt[4]]))
                    if first_only:
                        return found
        reach = max(margin_m, 1e-9)
        links = self.arm_links - set(self._finger_links) if fingers_free else self.arm_links
        for obstacle in self.obstacles:
            if obstacle.world_body in ignore:
                continue
            for pt in pb.getClosestPoints(kin.body, obstacle.body, margin_m, physicsClientId=self.client):
                if pt[3] in links and pt[8] < (-palm_depth_m if pt[3] == self._palm and palm_depth_m else reach):
                    found.append((self.link_names[pt[3]], obstacle.name))
                    if first_only:
                        return found
                    break
            if held is not None and any(
                pt[8] < reach for pt in pb.getClosestPoints(held, obstacle.body, margin_m, physicsClientId=self.client)
            ):
                found.append(("held object", obstacle.name))
                if first_only:
                    return found
        return found

    def _name(self, body: int) -> str:
        for obstacle in self.obstacles:
            if obstacle.body == body:
                return obstacle.name
        return f"body {body}"

    def valid(self, q: Sequence[float], margin_m: float, ignore: Sequence[int] = (), with_held: bool = True,
              fingers_free: bool = False, palm_depth_m: float = 0.0) -> bool:
        return not self.contacts(q, margin_m, ignore, first_only=True, with_held=with_held, fingers_free=fingers_free,
                                 palm_depth_m=palm_depth_m)

    def _place_held(self) -> int | None:
        if self.held is None:
            return None
        hand = self.kinematics.current_pose()
        offset = self.held_in_hand
        position = hand.position_m + hand.rotation @ offset.position_m
        rotation = hand.rotation @ offset.rotation
        pb.resetBasePositionAndOrientation(self.held, position.tolist(), quaternion_from_matrix(rotation).tolist(),
                                           physicsClientId=self.client)
        return self.held

    def held_lowest_z(self, q: Sequence[float]) -> float | None:
        """Height of the bottom of the held object's box with the arm at ``q`` (None: nothing held)."""
        self.kinematics.set_joints(np.asarray(q, dtype=float))
        held = self._place_held()
        if held is None:
            return None
        return float(pb.getAABB(held, -1, physicsClientId=self.client)[0][2])


def copy_body(source_client: int, body: int, target_client: int, mass_kg: float = 0.0,
              builder: Callable[[int], int] | None = None) -> int:
    """A static copy of ``body``'s collision shapes (every link, at its current pose) in ``target_client``.

    The copy is one multibody whose base carries the source's base shapes and whose links (fixed,
    one per source link with shapes) carry the rest, so its links stand where the source's are now.
    A ``builder`` (the one that made ``body``) makes the copy instead, put at the same pose; otherwise
    procedural meshes (no file) are copied as their link's bounding box."""
    if builder is not None:
        copy = builder(target_client)
        position, orientation = pb.getBasePositionAndOrientation(body, physicsClientId=source_client)
        pb.resetBasePositionAndOrientation(copy, position, orientation, physicsClientId=target_client)
        pb.changeDynamics(copy, -1, mass=mass_kg, physicsClientId=target_client)
        return copy
    links = [-1] + list(range(pb.getNumJoints(body, physicsClientId=source_client)))
    parts = []
    for link in links:
        shapes = pb.getCollisionShapeData(body, link, physicsClientId=source_client)
        if not shapes:
            continue
        if link == -1:
            position, orientation = pb.getBasePositionAndOrientation(body, physicsClientId=source_client)
        else:
            state = pb.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=source_client)
            position, orientation = state[0], state[1]
        static = pb.getDynamicsInfo(body, link, physicsClientId=source_client)[0] == 0.0
        shape = _shape_array(shapes, static, target_client, source_client, body, link, position, orientation)
        parts.append((shape, position, orientation))
    if not parts:
        raise ValueError(f"body {body} has no collision shapes to copy")
    (base_shape, base_pos, base_orn), rest = parts[0], parts[1:]
    inv_pos, inv_orn = pb.invertTransform(base_pos, base_orn)
    local = [pb.multiplyTransforms(inv_pos, inv_orn, pos, orn) for _, pos, orn in rest]
    return pb.createMultiBody(
        mass_kg, base_shape, basePosition=base_pos, baseOrientation=base_orn,
        linkMasses=[0] * len(rest), linkCollisionShapeIndices=[s for s, _, _ in rest],
        linkVisualShapeIndices=[-1] * len(rest), linkPositions=[p for p, _ in local],
        linkOrientations=[o for _, o in local], linkInertialFramePositions=[(0, 0, 0)] * len(rest),
        linkInertialFrameOrientations=[(0, 0, 0, 1)] * len(rest), linkParentIndices=[0] * len(rest),
        linkJointTypes=[pb.JOINT_FIXED] * len(rest), linkJointAxis=[(0, 0, 1)] * len(rest),
        physicsClientId=target_client,
    )


def _shape_array(shapes, static: bool, client: int, source_client: int, body: int, link: int,
                 position, orientation) -> int:
    kinds, kwargs = [], {"radii": [], "halfExtents": [], "lengths": [], "fileNames": [], "meshScales": [],
                         "collisionFramePositions": [], "collisionFrameOrientations": []}
    flags = 0
    for shape in shapes:
        geometry, dims, filename = shape[2], shape[3], shape[4]
        radius, half, length, name, scale = 0.0, [0.0] * 3, 0.0, "", [1.0] * 3
        if geometry == pb.GEOM_BOX:
            half = [d / 2 for d in dims]
        elif geometry == pb.GEOM_SPHERE:
            radius = dims[0]
        elif geometry in (pb.GEOM_CYLINDER, pb.GEOM_CAPSULE):
            length, radius = dims[0], dims[1]
        elif geometry == pb.GEOM_MESH and filename and filename.decode() not in ("", "unknown_file"):
            name, scale = filename.decode(), list(dims)
            if static:
                flags = pb.GEOM_FORCE_CONCAVE_TRIMESH
        else:  # a procedural mesh or something else: the link's bounding box stands in
            lo, hi = (np.array(v) for v in pb.getAABB(body, link, physicsClientId=source_client))
            inv_pos, inv_orn = pb.invertTransform(position, orientation)
            centre, _ = pb.multiplyTransforms(inv_pos, inv_orn, ((lo + hi) / 2).tolist(), (0, 0, 0, 1))
            return pb.createCollisionShape(pb.GEOM_BOX, halfExtents=((hi - lo) / 2).tolist(),
                                           collisionFramePosition=centre, physicsClientId=client)
        kinds.append(geometry)
        kwargs["radii"].append(radius)
        kwargs["halfExtents"].append(half)
        kwargs["lengths"].append(length)
        kwargs["fileNames"].append(name)
        kwargs["meshScales"].append(scale)
        kwargs["collisionFramePositions"].append(list(shape[5]))
        kwargs["collisionFrameOrientations"].append(list(shape[6]))
    if len(kinds) == 1:
        return pb.createCollisionShape(
            kinds[0], radius=kwargs["radii"][0], halfExtents=kwargs["halfExtents"][0], height=kwargs["lengths"][0],
            fileName=kwargs["fileNames"][0], meshScale=kwargs["meshScales"][0], flags=flags,
            collisionFramePosition=kwargs["collisionFramePositions"][0],
            collisionFrameOrientation=kwargs["collisionFrameOrientations"][0], physicsClientId=client)
    return pb.createCollisionShapeArray(kinds, flags=[flags] * len(kinds), physicsClientId=client, **kwargs)
