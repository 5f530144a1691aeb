"""Kinematics of one frame of a Pinocchio model, with its own ``pinocchio.Data``.

:class:`FrameKinematics` is the one place that computes the task frame's pose, Jacobian and bias
acceleration (eqs. 9-10) from Pinocchio. The robot (:attr:`voltarm.Robot.kinematics`) and each
task (:class:`voltarm.robot.Task`) hold their own instance, so neither overwrites the other's
intermediate results, nor the robot's dynamics (which use ``Robot.data``).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

FloatArray = np.ndarray

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class FrameKinematics:
    """Pose, world-aligned Jacobian and bias acceleration of frame ``frame_id`` of ``model``.

    Arguments are not checked (hot path); every result is a new array.
    """

    def __init__(self, model: pin.Model, frame_id: int) -> None:
        self.model = model
        self.data = model.createData()
        self.frame_id = frame_id
        self._zeros = np.zeros(model.nv)

    def position(self, q: FloatArray) -> FloatArray:
        """Origin of the frame in the world frame [m], 3."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array(self.data.oMf[self.frame_id].translation)

    def rotation(self, q: FloatArray) -> FloatArray:
        """Orientation of the frame in the world frame, 3 x 3."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array(self.data.oMf[self.frame_id].rotation)

    def linear_jacobian(self, q: FloatArray) -> FloatArray:
        """Linear Jacobian of the frame's origin, world-aligned [m/rad or -], 3 x n (eq. 9)."""
        J = pin.computeFrameJacobian(self.model, self.data, q, self.frame_id, _LWA)
        return np.array(np.asarray(J).reshape(6, self.model.nv)[:3])  # 1-D from eigenpy if nv = 1

    def pose_and_jacobian(self, q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """One pass: position (3), rotation (3 x 3) and the 6 x n world-aligned Jacobian
        (linear rows first)."""
        model, data, fid = self.model, self.data, self.frame_id
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacement(model, data, fid)
        J6 = np.asarray(pin.getFrameJacobian(model, data, fid, _LWA)).reshape(6, model.nv)
        placement = data.oMf[fid]
        return np.array(placement.translation), np.array(placement.rotation), J6

    def bias_acceleration(self, q: FloatArray, qd: FloatArray) -> FloatArray:
        """``Jdot(q, qd) qd`` [m/s^2], 3: the origin's acceleration when qdd = 0 (eq. 10)."""
        pin.forwardKinematics(self.model, self.data, q, qd, self._zeros)
        acc = pin.getFrameClassicalAcceleration(self.model, self.data, self.frame_id, _LWA)
        return np.array(acc.linear)
