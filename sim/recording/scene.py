"""The robot in the 3-D view: link geometry and link poses of a URDF, both from Pinocchio.

:class:`UrdfScene` loads the URDF with :func:`pinocchio.buildModelsFromUrdf` (kinematic model + visual
geometry model).  The visual model gives every link's shapes (box, cylinder, sphere, capsule, mesh)
with their placement in the link frame and their material colour; :meth:`UrdfScene.link_poses` gives
the world pose of every drawn link for a batch of joint configurations
(:func:`pinocchio.framesForwardKinematics`, the links' ``BODY`` frames).

:class:`LinkDriver` moves the links from a joint-state column of the recorder: after each batch of
that column is sent it computes the poses of the kept rows and sends one
:class:`rerun.Transform3D` column per link, ``<root>/<link>``, the link's shapes being logged once,
statically, under ``<root>/<link>/visual_<k>``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from wbc_modes.errors import SimulationError

from .columns import TIMELINE

__all__ = ["LinkDriver", "UrdfScene", "Visual"]

#: Colour of a shape whose URDF visual names no material (RGBA, 0–255).
DEFAULT_COLOR = (150, 150, 160, 255)


class Visual(NamedTuple):
    """One visual shape of a link.

    Attributes:
        translation: Position of the shape in the link frame [m], ``(3,)``.
        quaternion: Orientation of the shape in the link frame, ``[qx, qy, qz, qw]``.
        kind: ``"box"``, ``"cylinder"``, ``"sphere"``, ``"capsule"`` or ``"mesh"``.
        size: Half sizes ``(3,)`` of a box; ``(radius, length)`` of a cylinder / capsule (axis z);
            ``(radius,)`` of a sphere; the scale ``(3,)`` of a mesh [m or 1].
        color: RGBA 0–255.
        mesh: Mesh file of a ``"mesh"`` (else ``""``).
    """

    translation: np.ndarray
    quaternion: np.ndarray
    kind: str
    size: tuple[float, ...]
    color: tuple[int, ...]
    mesh: str = ""


def _visual(geom: Any, in_link: Any) -> Visual | None:
    """A :class:`Visual` from a Pinocchio ``GeometryObject`` (``None`` for a shape not drawn)."""
    import pinocchio as pin

    shape = geom.geometry
    name = type(shape).__name__
    if name == "Box":
        kind, size = "box", tuple(float(v) for v in shape.halfSide)
    elif name in ("Cylinder", "Capsule"):
        kind, size = name.lower(), (float(shape.radius), 2.0 * float(shape.halfLength))
    elif name == "Sphere":
        kind, size = "sphere", (float(shape.radius),)
    elif geom.meshPath and Path(geom.meshPath).is_file():
        kind, size = "mesh", tuple(float(v) for v in geom.meshScale)
    else:
        return None
    if geom.overrideMaterial:
        color = tuple(int(round(255 * min(max(float(c), 0.0), 1.0))) for c in geom.meshColor)
    else:
        color = DEFAULT_COLOR
    quat = pin.Quaternion(in_link.rotation).coeffs()  # [x, y, z, w]
    return Visual(
        in_link.translation.copy(), np.array(quat), kind, size, color, geom.meshPath if kind == "mesh" else ""
    )


class UrdfScene:
    """Link geometry and batched link poses of a URDF (Pinocchio model + visual model).

    Args:
        urdf: URDF file (meshes are looked up next to it and one folder up, for ``package://``).

    Attributes:
        model, data: Pinocchio model and data (fixed base at the URDF's root link).
        visuals: Link name -> its shapes, for every link with at least one drawable shape.
        links: The drawn links (keys of ``visuals``), the order of :meth:`link_poses`.
        movable: Names of the one-degree-of-freedom joints (revolute, continuous, prismatic).

    Raises:
        SimulationError: Pinocchio cannot load the file (missing, not a URDF, not a tree, a joint
            without ``<limit>``...); the message names the file.
    """

    def __init__(self, urdf: str | os.PathLike[str]) -> None:
        import pinocchio as pin

        path = Path(urdf)
        if not path.is_file():
            raise SimulationError(f"cannot read the scene URDF {str(path)!r}: no such file")
        try:
            model, visual = pin.buildModelsFromUrdf(
                str(path),
                package_dirs=[str(path.parent), str(path.parent.parent)],
                geometry_types=pin.GeometryType.VISUAL,
            )
        except Exception as exc:  # noqa: BLE001 - Pinocchio raises ValueError / RuntimeError
            raise SimulationError(
                f"cannot load the scene URDF {str(path)!r} with Pinocchio: {exc} "
                "(expected one tree of links, <limit> on every revolute / prismatic joint)"
            ) from None
        self.model, self.data = model, model.createData()
        self.visuals: dict[str, list[Visual]] = {}
        for geom in visual.geometryObjects:
            frame = model.frames[geom.parentFrame]
            # Pinocchio places shapes and frames relative to the parent joint: shape in the link frame
            v = _visual(geom, frame.placement.inverse() * geom.placement)
            if v is not None:
                self.visuals.setdefault(frame.name, []).append(v)
        self.links: tuple[str, ...] = tuple(self.visuals)
        self._frame_ids = [int(model.getFrameId(link, pin.FrameType.BODY)) for link in self.links]
        joints = list(zip(model.names[1:], model.joints[1:], strict=True))
        self.movable: tuple[str, ...] = tuple(str(n) for n, j in joints if j.nv == 1)
        self._q_neutral = pin.neutral(model)

    def _pin_q(self, joint_names: Sequence[str], q: np.ndarray) -> np.ndarray:
        """Rows of joint positions named ``joint_names`` -> Pinocchio configurations (others neutral)."""
        model = self.model
        out = np.tile(self._q_neutral, (q.shape[0], 1))
        for i, name in enumerate(joint_names):
            if name not in self.movable:
                raise SimulationError(
                    f"{name!r} is not a joint of the scene URDF; expected one of {list(self.movable)}"
                )
            joint = model.joints[model.getJointId(name)]
            if joint.nq == 1:
                out[:, joint.idx_q] = q[:, i]
            else:  # continuous joint: Pinocchio stores (cos, sin)
                out[:, joint.idx_q] = np.cos(q[:, i])
                out[:, joint.idx_q + 1] = np.sin(q[:, i])
        return out

    def link_poses(self, joint_names: Sequence[str], q: np.ndarray) -> np.ndarray:
        """World poses of the drawn links for a batch of joint configurations.

        Args:
            joint_names: Names of the columns of ``q`` (joints not named stay at 0).
            q: Joint positions ``(n, len(joint_names))`` [rad or m].

        Returns:
            ``(n, len(links), 7)`` poses ``[px, py, pz, qx, qy, qz, qw]`` [m], in the order of ``links``.

        Raises:
            SimulationError: A name is not a one-degree-of-freedom joint of the URDF.
        """
        import pinocchio as pin
        from scipy.spatial.transform import Rotation

        qs = self._pin_q(joint_names, np.atleast_2d(np.asarray(q, dtype=float)))
        model, data, ids = self.model, self.data, self._frame_ids
        T = np.empty((qs.shape[0], len(ids), 3, 4))
        for r in range(qs.shape[0]):
            pin.framesForwardKinematics(model, data, qs[r])
            oMf = data.oMf
            T[r] = [oMf[i].homogeneous[:3] for i in ids]
        out = np.empty((qs.shape[0], len(ids), 7))
        out[..., :3] = T[..., 3]
        out[..., 3:] = Rotation.from_matrix(T[..., :3].reshape(-1, 3, 3)).as_quat().reshape(-1, len(ids), 4)
        return out

    def log_visuals(self, rec: Any, rr: Any, entity: str, link: str) -> bool:
        """Log the shapes of ``link`` statically under ``<entity>/visual_<k>``.

        Args:
            rec: The :class:`rerun.RecordingStream`.
            rr: The ``rerun`` module.
            entity: Entity path of the link (its pose is logged there).
            link: URDF link name.

        Returns:
            Whether the link has shapes (nothing is logged otherwise).
        """
        for k, v in enumerate(self.visuals.get(link, ())):
            e = f"{entity}/visual_{k}"
            scale = v.size if v.kind == "mesh" else None
            pose = rr.Transform3D(translation=v.translation, quaternion=v.quaternion, scale=scale)
            rec.log(e, pose, static=True)
            colors = [v.color]
            if v.kind == "box":
                arch = rr.Boxes3D(half_sizes=[v.size], colors=colors, fill_mode="solid")
            elif v.kind == "cylinder":
                arch = rr.Cylinders3D(
                    radii=[v.size[0]], lengths=[v.size[1]], colors=colors, fill_mode="solid"
                )
            elif v.kind == "capsule":
                arch = rr.Capsules3D(radii=[v.size[0]], lengths=[v.size[1]], colors=colors)
            elif v.kind == "sphere":
                arch = rr.Ellipsoids3D(half_sizes=[[v.size[0]] * 3], colors=colors, fill_mode="solid")
            else:
                arch = rr.Asset3D(path=v.mesh)
            rec.log(e, arch, static=True)
        return link in self.visuals


class LinkDriver:
    """Moves the URDF's drawn links from the batches of a joint-state column.

    Hooked as the column's :attr:`~sim.recording.columns.Column.on_send`: keeps every ``every``-th row
    (counted over the whole run), computes the link poses of the kept rows and sends one
    :class:`rerun.Transform3D` column per link to ``<root>/<link>``.

    Args:
        scene: The URDF.
        joint_names: Names of the columns of the joint-state channel (joints of the URDF).
        rec: The :class:`rerun.RecordingStream`.
        rr: The ``rerun`` module.
        root: Entity path under which the links are logged (``"/scene/robot"``).
        every: Keep every n-th joint-state row (>= 1).
    """

    def __init__(
        self, scene: UrdfScene, joint_names: Sequence[str], rec: Any, rr: Any, root: str, every: int
    ) -> None:
        self.scene, self.joint_names = scene, tuple(joint_names)
        self.root, self.every = root, max(1, int(every))
        self._rec, self._rr = rec, rr
        self._rows = 0
        for link in scene.links:
            scene.log_visuals(rec, rr, f"{root}/{link}", link)

    def __call__(self, times: np.ndarray, q: np.ndarray) -> None:
        """Send the link poses of one batch of joint states.

        Args:
            times: ``sim_time`` of the rows [s], ``(n,)``.
            q: Joint positions ``(n, len(joint_names))`` [rad or m].
        """
        rr = self._rr
        sel = (np.arange(self._rows, self._rows + len(times)) % self.every) == 0
        self._rows += len(times)
        if not sel.any():
            return
        t = times[sel].copy()
        poses = self.scene.link_poses(self.joint_names, q[sel])
        for k, link in enumerate(self.scene.links):
            self._rec.send_columns(
                f"{self.root}/{link}",
                indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                columns=rr.Transform3D.columns(translation=poses[:, k, :3], quaternion=poses[:, k, 3:]),
            )
