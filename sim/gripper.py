"""The Fetch's parallel gripper in the simulator: two coupled prismatic fingers.

A gear constraint (ratio -1 between the two finger joints, whose axes point in opposite directions)
ties the fingers together, so they always open and close by the same amount and stay centred on
``gripper_link``: the first finger to touch an object pushes it towards the centre until the other
touches too, as the real gripper's linkage does. Both finger joints are then driven towards the same
target with position control capped at the URDF effort limit (``FINGER_EFFORT_N``), so a closed
gripper squeezes with a bounded force instead of crushing through the object.

Finger joint value 0 is closed (pads touching at gripper_link's origin), 0.05 m is fully open, so the
opening between the pads is the sum of the two joint values.
"""

from __future__ import annotations

import numpy as np
import pybullet as pb

from sim.fetch_model import FINGER_EFFORT_N, FINGER_JOINTS, FINGER_LINKS, FINGER_TRAVEL_M
from sim.world import SimWorld

GRIP_FORCE_N = 20.0
"""Squeeze of each finger when closing. The URDF allows 60 N (the real gripper's maximum), but at 60 N
the contact solver lets the pads sink millimetres into light objects and the jitter walks them out of
the grip during a lift; 20 N holds the catalog's objects (up to 0.25 kg) with a wide margin."""
PAD_SPINNING_FRICTION_M = 0.01
"""Torsional friction of the finger pads. Bullet combines it with the object's lateral friction, so a
pad resists up to about 0.01 m x friction x squeeze of twist about its normal: what the contact patch
of a real rubber pad, a centimetre or two across, does. Point contacts alone let an object pinched
off its centre of mass swing about the line between the pads while it is carried."""
CLOSE_SPEED_M_S = 0.05
"""Speed of each finger while closing: slow enough not to flick a light object away."""
OPEN_SPEED_M_S = 0.1
_GEAR_FORCE_N = 500.0


class Gripper:
    """Opens, closes and senses the two fingers of the world's robot."""

    def __init__(self, world: SimWorld):
        self.world = world
        self.joints = [world.joint_index(name) for name in FINGER_JOINTS]
        self.links = [world.link_index(name) for name in FINGER_LINKS]
        client = world.client
        self._gear = pb.createConstraint(
            world.robot, self.links[0], world.robot, self.links[1], pb.JOINT_GEAR, [0, 1, 0], [0, 0, 0], [0, 0, 0],
            physicsClientId=client,
        )
        pb.changeConstraint(self._gear, gearRatio=-1.0, maxForce=_GEAR_FORCE_N, erp=0.2, physicsClientId=client)
        self._friction = [pb.getDynamicsInfo(world.robot, link, physicsClientId=client)[1] for link in self.links]
        self._grip(True)  # anchored friction: contacts do not creep under a steady load
        for link in self.links:
            pb.changeDynamics(world.robot, link, spinningFriction=PAD_SPINNING_FRICTION_M, physicsClientId=client)
        self.target_m = FINGER_TRAVEL_M
        """Current finger joint target (each finger)."""
        self._ignoring: list[int] = []

    # ----- commands -----
    def command(self, finger_m: float, speed_m_s: float = OPEN_SPEED_M_S, force_n: float = FINGER_EFFORT_N) -> None:
        """Drive both fingers towards ``finger_m`` (0 closed .. 0.05 open); takes effect as physics steps."""
        self.target_m = float(np.clip(finger_m, 0.0, FINGER_TRAVEL_M))
        for joint in self.joints:
            pb.setJointMotorControl2(
                self.world.robot, joint, pb.POSITION_CONTROL, targetPosition=self.target_m, force=force_n,
                maxVelocity=speed_m_s, positionGain=0.5, velocityGain=1.0, physicsClientId=self.world.client,
            )

    def open(self, steps: int | None = None) -> bool:
        """Open fully, stepping physics until open (or ``steps`` run out); whether the fingers got there.

        While the fingers open, their friction is switched off (and restored once they are open). A
        released object rests on something already; but when it has turned in the grip, a pad can
        touch its edge with the load of the object pressed onto the table, and that friction (with an
        anchor, even more) pinned the fingers, so the retreat dragged the "released" object away.
        """
        self.command(FINGER_TRAVEL_M, OPEN_SPEED_M_S)
        limit = steps if steps is not None else int(0.8 / self.world.time_step_s)
        self._grip(False)
        try:
            for _ in range(limit):
                if self.width_m() > 2 * FINGER_TRAVEL_M - 0.002:
                    break
                self.world.step()
        finally:
            self._grip(True)
        return self.width_m() > 2 * FINGER_TRAVEL_M - 0.002

    def let_go(self, body: int, steps: int) -> bool:
        """Open when :meth:`open` could not because a pad has sunk into ``body`` (a solver artefact:
        the object turned in the grip and was pressed onto the table): stop the fingers colliding with
        it, open, and leave them so until :meth:`restore_collisions`, after the hand has moved away.
        Whether the fingers opened."""
        for link in self.links:
            pb.setCollisionFilterPair(self.world.robot, body, link, -1, 0, physicsClientId=self.world.client)
        self._ignoring.append(body)
        return self.open(steps)

    def restore_collisions(self, clear_only: bool = False) -> None:
        """Undo :meth:`let_go`. With ``clear_only``, only for the bodies no finger is in now: switching
        collisions back on while a finger is inside an object makes the solver throw them apart, so those
        stay off until a later call finds the hand away (:meth:`sim.robot.SimRobot.make_safe` after its
        stow, :func:`sim.execution.execute_grasp` before a new grasp)."""
        kept = []
        for body in self._ignoring:
            if clear_only and self._inside(body):
                kept.append(body)
                continue
            for link in self.links:
                pb.setCollisionFilterPair(self.world.robot, body, link, -1, 1, physicsClientId=self.world.client)
        self._ignoring = kept

    @property
    def ignoring(self) -> tuple[int, ...]:
        """The bodies the fingers pass through since :meth:`let_go` (none once collisions are restored)."""
        return tuple(self._ignoring)

    def _inside(self, body: int) -> bool:
        """Whether a finger touches or overlaps ``body`` (pybullet's closest points ignore the filter)."""
        return any(pb.getClosestPoints(self.world.robot, body, 0.001, linkIndexA=link, physicsClientId=self.world.client)
                   for link in self.links)

    def _grip(self, on: bool) -> None:
        """The pads' friction for holding (anchored, as the world set it) or none at all for letting go."""
        for link, friction in zip(self.links, self._friction):
            pb.changeDynamics(self.world.robot, link, lateralFriction=friction if on else 0.0, frictionAnchor=int(on),
                              physicsClientId=self.world.client)

    def close(self, max_s: float = 1.2, settle_steps: int = 24, force_n: float = GRIP_FORCE_N) -> float:
        """Close with force-limited control until the fingers stop (on an object or fully shut).

        Returns the opening between the pads, in metres. The close command stays active afterwards,
        so the grip holds while the arm moves.
        """
        self.command(0.0, CLOSE_SPEED_M_S, force_n)
        dt = self.world.time_step_s
        previous = self.width_m()
        still = 0
        for _ in range(int(max_s / dt)):
            self.world.step()
            width = self.width_m()
            still = still + 1 if abs(previous - width) < 0.2 * CLOSE_SPEED_M_S * dt else 0
            previous = width
            if width < 0.001 or still >= settle_steps:
                break
        return self.width_m()

    def set_open_kinematic(self, finger_m: float = FINGER_TRAVEL_M) -> None:
        """Put both fingers at ``finger_m`` at once (no physics), and hold them there."""
        for joint in self.joints:
            pb.resetJointState(self.world.robot, joint, finger_m, 0.0, physicsClientId=self.world.client)
        self.command(finger_m)

    # ----- sensing -----
    def finger_positions_m(self) -> np.ndarray:
        """(right, left) finger joint values."""
        states = pb.getJointStates(self.world.robot, self.joints, physicsClientId=self.world.client)
        return np.array([s[0] for s in states])

    def width_m(self) -> float:
        """Opening between the pads."""
        return float(self.finger_positions_m().sum())

    def contacts(self) -> tuple[set[int], set[int]]:
        """Bodies touching the (right, left) finger, as pybullet body ids (the robot itself excluded)."""
        found: list[set[int]] = []
        for link in self.links:
            points = pb.getContactPoints(bodyA=self.world.robot, linkIndexA=link, physicsClientId=self.world.client)
            found.append({pt[2] for pt in points if pt[2] != self.world.robot})
        return found[0], found[1]

    def held_body(self) -> int | None:
        """The body both fingers touch (an object between the pads), or None."""
        right, left = self.contacts()
        both = right & left
        if self.world.table is not None:
            both.discard(self.world.table.body)
        return min(both) if both else None
