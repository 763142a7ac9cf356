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
        self._anchor(True)  # anchored friction: contacts do not creep under a steady load
        self.target_m = FINGER_TRAVEL_M
        """Current finger joint target (each finger)."""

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

        While the fingers open, their anchored friction is switched off (and restored once they are
        open): an anchor on a pad that also touches an object's edge can otherwise pin the finger in
        place, and the hand then drags the "released" object away on its retreat.
        """
        self.command(FINGER_TRAVEL_M, OPEN_SPEED_M_S)
        limit = steps if steps is not None else int(0.8 / self.world.time_step_s)
        self._anchor(False)
        try:
            for _ in range(limit):
                if self.width_m() > 2 * FINGER_TRAVEL_M - 0.002:
                    break
                self.world.step()
        finally:
            self._anchor(True)
        return self.width_m() > 2 * FINGER_TRAVEL_M - 0.002

    def _anchor(self, on: bool) -> None:
        for link in self.links:
            pb.changeDynamics(self.world.robot, link, frictionAnchor=int(on), physicsClientId=self.world.client)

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
