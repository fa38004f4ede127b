"""Robot descriptions: one URDF plus the metadata a controller needs, loaded by name or from a path.

>>> from wbc_modes.robot import description as robots
>>> desc = robots.load("elastic_quadruped")     # or "solo8", "a1_planar": a folder of the robots/ data package
>>> desc.urdf                                   # path of the URDF (same file for Pinocchio and PyBullet)

A user's robot needs no change to the package: ``robots.load("path/to/my_robot")`` loads a folder holding a
``description.json`` (or the path of such a JSON file) whose ``urdf`` is relative to that folder.
:func:`generate_elastic_quadruped` writes one for a variant of the paper's robot from a parameters file.

Every description has the same planar base: the URDF root is fixed to the world and followed by three
joints ``base_x`` (prismatic +x), ``base_z`` (prismatic +z) and ``base_pitch`` (revolute about -y), so
``q = [x, z, φ, q_joints...]`` with φ > 0 nose up, and ``(x, z, φ)`` are the reduced model's ``x_b``.
Joint coordinates are ordered as :attr:`RobotDescription.joint_names` (FL hip, FL knee, FR hip, ...,
HR knee) everywhere in this project; adapters map them to Pinocchio / PyBullet by name.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import sys
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import robots as _data  # the data package: its folder

from ..cache import default_cache_dir
from ..errors import RobotDescriptionError

__all__ = ["HERE", "LEG_NAMES", "LegDescription", "RobotDescription", "available", "description_file",
           "example_robot_data_dir", "generate_elastic_quadruped", "load"]

#: The robots/ data package's folder: one sub-folder per robot.
HERE = _data.HERE
LEG_NAMES: tuple[str, ...] = ("FL", "FR", "HL", "HR")


@dataclass(frozen=True)
class LegDescription:
    """One leg.

    Attributes:
        name: "FL", "FR", "HL" or "HR".
        hip: Hip joint name (URDF).
        knee: Knee joint name (URDF).
        foot_frame: Frame at the centre of the foot sphere (Pinocchio frame = URDF link name).
        foot_link: URDF link carrying the foot's collision shape (the PyBullet link reporting contacts).
        end: "front" or "hind".
        side: "left" or "right".
        knee_points: "forward" or "backward" — the knee's direction (the IK branch).
    """

    name: str
    hip: str
    knee: str
    foot_frame: str
    foot_link: str
    end: str
    side: str
    knee_points: str

    @property
    def joints(self) -> tuple[str, str]:
        """(hip, knee) joint names."""
        return (self.hip, self.knee)


@dataclass(frozen=True)
class RobotDescription:
    """A robot: its URDF and the metadata of the legs, gaits, limits and springs.

    Attributes:
        name: Robot name (``robots.load`` key).
        urdf: Absolute path of the URDF (planar base included).
        base_joints: The three planar-base joints (x, z, pitch).
        trunk_frame: The trunk link / frame (its origin is the base coordinates' point).
        legs: Legs by name, in the order ``leg_names``.
        leg_names: ("FL", "FR", "HL", "HR").
        diagonal_pairs: Diagonal pairs as (hind, front), each carrying one copy of U_k (§VI-A).
        gaits: Leg groups per gait: "trot" alternates FL+HR and FR+HL, "pronk" uses all four legs.
        q_fix_pair: Retracted configuration of a swing pair (hind hip, hind knee, front hip, front knee)
            [rad] (paper §VI-B: [+1.2, -1.4, -1.0, +1.6] for the elastic quadruped).
        torque_limits: Motor torque limit per joint name [N m].
        foot_radius: Radius of the foot collision sphere [m].
        springs: Default spring constants {"k_alpha" [N m/rad], "k_r" [N/m], "r0" [m]}.
        total_mass: Expected total mass [kg] (checked against the URDF by the tests).
        base_pitch_sign: +1: q[2] is the pitch φ with φ > 0 nose up.
        reduced_model: Published reduced-model values that replace the ones computed through Pinocchio
            (``{"m": kg, "I_b": kg m²}``, both optional; the paper's robot: Table I's rounded 4.3 kg, 0.1 kg m²),
            ``{}``: everything from the URDF (:meth:`wbc_modes.params.SagittalGeometry.from_robot`).
        gait: The gait energies of this robot and its springs (all optional; ``wbc-modes design`` proposes
            them): ``energy_range`` [E_min, E_max] of the swing eigenmanifold [J], ``default_energy`` E^d of a
            run without ``--energy`` / ``--speed`` [J] (also the start-up ramp's first plan),
            ``ramp_per_stride`` [J], ``start_height`` of the trunk at rest at t = 0 [m]; and how its presets are
            adapted: ``swing_hold`` (``"attack"`` or ``"least_torque"``: the angle the swing legs are held at,
            ``SwingDesign.hold``), ``takeoff_feasibility`` (``true``: every gait also takes off when the passive
            ground forces leave the feasible set, eq. (15) measured on the robot, as the pronk preset does),
            ``landing_pitch`` (``true``: the pronk lands its trunk level, :mod:`wbc_modes.control.landing`: for
            legs heavy enough that their swing in flight turns the trunk).
        directory: Folder of the description files.
        comment: Free-text notes from the description file.
    """

    name: str
    urdf: str
    base_joints: tuple[str, str, str]
    trunk_frame: str
    legs: Mapping[str, LegDescription]
    leg_names: tuple[str, ...]
    diagonal_pairs: tuple[tuple[str, str], ...]
    gaits: Mapping[str, tuple[tuple[str, ...], ...]]
    q_fix_pair: tuple[float, float, float, float]
    torque_limits: Mapping[str, float]
    foot_radius: float
    springs: Mapping[str, float]
    total_mass: float
    base_pitch_sign: int = 1
    reduced_model: Mapping[str, float] = field(default_factory=dict)
    gait: Mapping[str, Any] = field(default_factory=dict)
    directory: str = ""
    comment: str = field(default="", repr=False)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The 8 actuated joints in project order: FL hip, FL knee, FR hip, FR knee, HL ..., HR ..."""
        return tuple(j for leg in self.leg_names for j in self.legs[leg].joints)

    @property
    def all_joint_names(self) -> tuple[str, ...]:
        """Base joints then actuated joints: the order of ``q`` and ``v`` (11 entries)."""
        return (*self.base_joints, *self.joint_names)

    @property
    def foot_frames(self) -> tuple[str, ...]:
        """Foot frames in leg order."""
        return tuple(self.legs[leg].foot_frame for leg in self.leg_names)

    @property
    def q_fix(self) -> dict[str, tuple[float, float]]:
        """Retracted (hip, knee) per leg [rad], from ``q_fix_pair`` by the leg's end."""
        h, f = self.q_fix_pair[:2], self.q_fix_pair[2:]
        return {n: (f if self.legs[n].end == "front" else h) for n in self.leg_names}

    def q_fix_joints(self) -> list[float]:
        """``q_fix`` as an 8-vector in ``joint_names`` order [rad]."""
        fix = self.q_fix
        return [v for leg in self.leg_names for v in fix[leg]]

    def torque_limit_vector(self) -> list[float]:
        """Torque limits [N m] in ``joint_names`` order."""
        return [float(self.torque_limits[j]) for j in self.joint_names]

    def leg_joint_indices(self, legs: tuple[str, ...] | list[str]) -> list[int]:
        """Indices into ``joint_names`` (0..7) of the joints of ``legs``."""
        self.check_legs(legs)
        names = self.joint_names
        return [names.index(j) for leg in legs for j in self.legs[leg].joints]

    def check_legs(self, legs: tuple[str, ...] | list[str]) -> None:
        """Raise :class:`RobotDescriptionError` if a leg name is unknown."""
        for leg in legs:
            if leg not in self.legs:
                raise RobotDescriptionError(f"unknown leg {leg!r}; the legs of {self.name!r} are {list(self.legs)}")

    def pair_of(self, leg: str) -> tuple[str, str]:
        """The diagonal pair (hind, front) containing ``leg``."""
        for pair in self.diagonal_pairs:
            if leg in pair:
                return pair
        raise RobotDescriptionError(f"leg {leg!r} is in no diagonal pair of {self.name!r}: {self.diagonal_pairs}")


# ---------------------------------------------------------------------------------------------- loading
def _require(d: Mapping[str, Any], key: str, where: str) -> Any:
    if key not in d:
        raise RobotDescriptionError(f"{where}: missing key {key!r} (keys present: {sorted(d)})")
    return d[key]


def _parse(d: Mapping[str, Any], urdf: Path, directory: Path, source: Path | None = None) -> RobotDescription:
    where = str(source if source is not None else directory / "description.json")
    legs_raw = _require(d, "legs", where)
    if sorted(legs_raw) != sorted(LEG_NAMES):
        raise RobotDescriptionError(f"{where}: legs must be {list(LEG_NAMES)}, got {sorted(legs_raw)}")
    legs: dict[str, LegDescription] = {}
    for name in LEG_NAMES:
        ld = legs_raw[name]
        leg = LegDescription(
            name=name,
            **{k: str(_require(ld, k, f"{where} legs.{name}")) for k in
               ("hip", "knee", "foot_frame", "foot_link", "end", "side", "knee_points")},
        )
        if leg.end not in ("front", "hind") or leg.side not in ("left", "right"):
            raise RobotDescriptionError(f"{where} legs.{name}: end/side must be front|hind, left|right; got "
                                        f"{leg.end!r}/{leg.side!r}")
        if leg.knee_points not in ("forward", "backward"):
            raise RobotDescriptionError(f"{where} legs.{name}: knee_points must be 'forward' or 'backward', "
                                        f"got {leg.knee_points!r}")
        legs[name] = leg
    pairs = tuple(tuple(p) for p in _require(d, "diagonal_pairs", where))
    for h, f in pairs:
        if legs[h].end != "hind" or legs[f].end != "front":
            raise RobotDescriptionError(f"{where}: diagonal pair {(h, f)} must be (hind, front)")
    gaits = {g: tuple(tuple(group) for group in groups) for g, groups in _require(d, "gaits", where).items()}
    q_fix = tuple(float(v) for v in _require(d, "q_fix_pair", where))
    if len(q_fix) != 4:
        raise RobotDescriptionError(f"{where}: q_fix_pair must have 4 entries [hind hip, hind knee, front hip, "
                                    f"front knee], got {q_fix}")
    tl = _require(d, "torque_limits", where)
    torque_limits = {leg.hip: float(tl["hip"]) for leg in legs.values()}
    torque_limits.update({leg.knee: float(tl["knee"]) for leg in legs.values()})
    desc = RobotDescription(
        name=str(_require(d, "name", where)),
        urdf=str(urdf),
        base_joints=tuple(_require(d, "base_joints", where)),  # type: ignore[arg-type]
        trunk_frame=str(_require(d, "trunk_frame", where)),
        legs=legs,
        leg_names=LEG_NAMES,
        diagonal_pairs=pairs,  # type: ignore[arg-type]
        gaits=gaits,
        q_fix_pair=q_fix,  # type: ignore[arg-type]
        torque_limits=torque_limits,
        foot_radius=float(_require(d, "foot_radius", where)),
        springs={k: float(v) for k, v in _require(d, "springs", where).items()},
        total_mass=float(_require(d, "total_mass", where)),
        base_pitch_sign=int(d.get("base_pitch_sign", 1)),
        reduced_model=_reduced_model(d.get("reduced_model", {}), where),
        gait=_gait_block(d.get("gait", {}), where),
        directory=str(directory),
        comment=str(d.get("comment", "")),
    )
    _check_against_urdf(desc)
    return desc


def _finite_positive(v: Any, where: str) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise RobotDescriptionError(f"{where} must be a number, got {v!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise RobotDescriptionError(f"{where} must be finite and > 0, got {v!r}")
    return x


def _reduced_model(d: Any, where: str) -> dict[str, float]:
    """The optional ``reduced_model`` block: published m [kg], I_b [kg m²] (validated)."""
    if not isinstance(d, Mapping):
        raise RobotDescriptionError(f"{where}: reduced_model must be an object {{'m': kg, 'I_b': kg m^2}}, got {d!r}")
    unknown = sorted(set(d) - {"m", "I_b"})
    if unknown:
        raise RobotDescriptionError(f"{where}: unknown reduced_model keys {unknown}; expected 'm', 'I_b'")
    return {k: _finite_positive(v, f"{where} reduced_model.{k}") for k, v in d.items()}


def _gait_block(d: Any, where: str) -> dict[str, Any]:
    """The optional ``gait`` block (see :class:`RobotDescription`), validated."""
    keys = {"energy_range", "default_energy", "ramp_per_stride", "start_height", "swing_hold", "takeoff_feasibility",
            "landing_pitch"}
    if not isinstance(d, Mapping):
        raise RobotDescriptionError(f"{where}: gait must be an object with keys {sorted(keys)}, got {d!r}")
    unknown = sorted(set(d) - keys)
    if unknown:
        raise RobotDescriptionError(f"{where}: unknown gait keys {unknown}; expected some of {sorted(keys)}")
    out: dict[str, Any] = {}
    if "energy_range" in d:
        er = d["energy_range"]
        if not (isinstance(er, (list, tuple)) and len(er) == 2):
            raise RobotDescriptionError(f"{where}: gait.energy_range must be [E_min, E_max] [J], got {er!r}")
        lo, hi = (_finite_positive(v, f"{where} gait.energy_range") for v in er)
        if not lo < hi:
            raise RobotDescriptionError(f"{where}: gait.energy_range needs E_min < E_max, got {er!r}")
        out["energy_range"] = (lo, hi)
    for k in ("default_energy", "ramp_per_stride", "start_height"):
        if k in d:
            out[k] = _finite_positive(d[k], f"{where} gait.{k}")
    if "swing_hold" in d:
        if d["swing_hold"] not in ("attack", "least_torque"):
            raise RobotDescriptionError(f"{where}: gait.swing_hold must be 'attack' or 'least_torque', got {d['swing_hold']!r}")
        out["swing_hold"] = str(d["swing_hold"])
    if "takeoff_feasibility" in d:
        if not isinstance(d["takeoff_feasibility"], bool):
            raise RobotDescriptionError(f"{where}: gait.takeoff_feasibility must be true or false, got "
                                        f"{d['takeoff_feasibility']!r}")
        out["takeoff_feasibility"] = d["takeoff_feasibility"]
    if "landing_pitch" in d:
        if not isinstance(d["landing_pitch"], bool):
            raise RobotDescriptionError(f"{where}: gait.landing_pitch must be true or false, got {d['landing_pitch']!r}")
        out["landing_pitch"] = d["landing_pitch"]
    if "default_energy" in out and "energy_range" in out:
        lo, hi = out["energy_range"]
        if not lo <= out["default_energy"] <= hi:
            raise RobotDescriptionError(f"{where}: gait.default_energy {out['default_energy']} J outside "
                                        f"energy_range [{lo}, {hi}] J")
    return out


def _check_against_urdf(desc: RobotDescription) -> None:
    """Every joint / frame named by the description exists in the URDF."""
    try:
        root = ET.parse(desc.urdf).getroot()
    except (OSError, ET.ParseError) as exc:
        raise RobotDescriptionError(f"cannot read URDF {desc.urdf!r} of robot {desc.name!r}: {exc}") from exc
    joints = {j.get("name") for j in root.iter("joint")}
    links = {link.get("name") for link in root.iter("link")}
    for j in (*desc.base_joints, *desc.joint_names):
        if j not in joints:
            raise RobotDescriptionError(f"robot {desc.name!r}: joint {j!r} not in {desc.urdf}")
    for leg in desc.legs.values():
        for link in (leg.foot_frame, leg.foot_link):
            if link not in links:
                raise RobotDescriptionError(f"robot {desc.name!r}: link {link!r} not in {desc.urdf}")
    if desc.trunk_frame not in links:
        raise RobotDescriptionError(f"robot {desc.name!r}: trunk link {desc.trunk_frame!r} not in {desc.urdf}")


def example_robot_data_dir() -> Path:
    """The ``robots`` folder shipped by the example-robot-data wheel.

    The wheel installs it under ``site-packages/cmeel.prefix/share/example-robot-data/robots``; the
    environment variable ``EXAMPLE_ROBOT_DATA_DIR`` overrides the search.
    """
    env = os.environ.get("EXAMPLE_ROBOT_DATA_DIR")
    candidates = [Path(env)] if env else []
    candidates += [Path(p) / "cmeel.prefix" / "share" / "example-robot-data" / "robots" for p in sys.path if p]
    for c in candidates:
        if (c / "solo_description").is_dir():
            return c
    raise RobotDescriptionError(
        "example-robot-data not found: looked for cmeel.prefix/share/example-robot-data/robots on sys.path "
        "(install the 'sim' extra: example-robot-data==6.0.0, or set EXAMPLE_ROBOT_DATA_DIR)"
    )


PLANAR_BASE_XML = """
  <link name="planar_world"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0"/><inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/></inertial></link>
  <joint name="base_x" type="prismatic"><parent link="planar_world"/><child link="base_x_link"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/><limit lower="-100.0" upper="100.0" effort="0.0" velocity="100.0"/></joint>
  <link name="base_x_link"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0"/><inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/></inertial></link>
  <joint name="base_z" type="prismatic"><parent link="base_x_link"/><child link="base_z_link"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-10.0" upper="10.0" effort="0.0" velocity="100.0"/></joint>
  <link name="base_z_link"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0"/><inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/></inertial></link>
  <joint name="base_pitch" type="revolute"><parent link="base_z_link"/><child link="{trunk}"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 -1 0"/><limit lower="-6.2832" upper="6.2832" effort="0.0" velocity="100.0"/></joint>
"""


ZERO_INERTIAL = ('<inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.0"/>'
                 '<inertia ixx="0.0" ixy="0.0" ixz="0.0" iyy="0.0" iyz="0.0" izz="0.0"/></inertial>')


def planar_wrapper_urdf(source: Path, trunk: str, package_root: Path, locked: tuple[str, ...] = ()) -> str:
    """Text of ``source`` with the planar base prepended and ``package://`` mesh paths made absolute.

    The wrapped robot's root link ``trunk`` becomes the child of ``base_pitch``; ``package_root`` is the
    folder that ``package://example-robot-data/robots/`` points to.  The joints named in ``locked`` become
    fixed (e.g. A1's hip abduction: its legs then move in the sagittal plane), and a link without an
    ``<inertial>`` gets an explicit zero one (PyBullet gives such a link 1 kg).

    Raises:
        RobotDescriptionError: no robot / link element, or a locked joint that is not a revolute joint of the file.
    """
    text = source.read_text()
    text = text.replace("package://example-robot-data/robots/", str(package_root) + "/")
    for name in locked:
        pat = re.compile(r'(<joint\s+name="' + re.escape(name) + r'"\s+type=")(revolute|continuous)(")')
        text, n = pat.subn(r"\g<1>fixed\g<3>", text)
        if n != 1:
            raise RobotDescriptionError(f"{source}: no revolute joint {name!r} to lock")
    text = re.sub(r"(<link\s+name=\"[^\"]*\"\s*>)((?:(?!</link>).)*?)(</link>)",
                  lambda m: m.group(0) if "<inertial" in m.group(2) else m.group(1) + ZERO_INERTIAL + m.group(2)
                  + m.group(3), text, flags=re.S)
    head, sep, tail = text.partition("<link ")
    if not sep or "<robot" not in head:
        raise RobotDescriptionError(f"{source}: no <robot> / <link> element found")
    return head + PLANAR_BASE_XML.format(trunk=trunk).lstrip("\n") + "  " + sep + tail


def _wrapped_urdf(directory: Path, d: Mapping[str, Any]) -> Path:
    """The planar wrapper of an example-robot-data URDF (``urdf_source``), content-addressed in the cache."""
    src_dir = example_robot_data_dir()
    where = str(directory / "description.json")
    rel = str(_require(d, "urdf_source", where)).split(":", 1)[1]
    locked = d.get("locked_joints", [])
    if not isinstance(locked, list) or not all(isinstance(j, str) for j in locked):
        raise RobotDescriptionError(f"{where}: locked_joints must be a list of joint names, got {locked!r}")
    text = planar_wrapper_urdf(src_dir / rel, str(_require(d, "trunk_frame", where)), src_dir, tuple(locked))
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    cache = default_cache_dir() / "urdf"  # the project's one cache folder ($WBC_MODES_CACHE)
    cache.mkdir(parents=True, exist_ok=True)
    path = cache / f"{re.sub(r'[^A-Za-z0-9_]', '_', str(d.get('name', 'robot')))}_planar_{digest}.urdf"
    if not path.exists():
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text)
        os.replace(tmp, path)
    return path


def available() -> tuple[str, ...]:
    """Names accepted by :func:`load`."""
    return tuple(sorted(p.name for p in HERE.iterdir() if (p / "description.json").is_file()))


_CACHE: dict[Any, RobotDescription] = {}


def description_file(robot: str) -> Path:
    """The description file of a name (the package's folders) or of a folder / JSON file path (what :func:`load`
    reads), resolved.

    Raises:
        RobotDescriptionError: an unknown name, or a path without a description file.
    """
    known = available()
    if robot in known:
        return HERE / robot / "description.json"
    path = Path(robot).expanduser()
    if not (path.exists() or os.sep in robot or "/" in robot or robot.endswith(".json")):
        raise RobotDescriptionError(f"unknown robot {robot!r}; known robots: {list(known)}, or give the path of a "
                                    "folder holding description.json (or of the JSON file)")
    file = path / "description.json" if path.is_dir() else path
    if not file.is_file():
        raise RobotDescriptionError(f"robot {robot!r}: no description file {file} (a path must be a folder holding "
                                    f"description.json or the JSON file itself; known robot names: {list(known)})")
    return file.resolve()


def load(robot: str | os.PathLike[str]) -> RobotDescription:
    """Load a robot description by name ("elastic_quadruped" or "solo8") or from a path.

    Args:
        robot: A name of :func:`available`, or a folder holding ``description.json``, or a description JSON
            file.  The file's ``urdf`` is relative to its folder (or absolute); or ``urdf_source`` names an
            example-robot-data URDF to wrap with the planar base (as Solo8).

    Raises:
        RobotDescriptionError: unknown name, missing or unreadable files, or files inconsistent with the URDF.
    """
    name = os.fspath(robot)
    if not isinstance(name, str) or not name:
        raise RobotDescriptionError(f"robot must be a name or a path, got {robot!r}")
    file = description_file(name)
    key = (str(file), file.stat().st_mtime_ns)  # a regenerated description is reloaded
    if key in _CACHE:
        return _CACHE[key]
    directory = file.parent
    try:
        with open(file) as fh:
            d = json.load(fh)
    except (OSError, ValueError) as exc:
        raise RobotDescriptionError(f"cannot read robot description {file}: {exc}") from exc
    if not isinstance(d, dict):
        raise RobotDescriptionError(f"{file}: a robot description must be a JSON object")
    if "urdf" in d:
        urdf = directory / str(d["urdf"])
    elif str(d.get("urdf_source", "")).startswith("example-robot-data:"):
        urdf = _wrapped_urdf(directory, d)
    else:
        raise RobotDescriptionError(f"{file}: needs 'urdf' or 'urdf_source'")
    if not urdf.is_file():
        raise RobotDescriptionError(f"robot {name!r}: URDF {urdf} does not exist")
    desc = _parse(d, urdf, directory, file)
    _CACHE[key] = desc
    return desc


def generate_elastic_quadruped(parameters: str | os.PathLike[str], out_dir: str | os.PathLike[str],
                               name: str | None = None) -> Path:
    """Write a variant of the paper's robot (URDF + ``description.json``) into a folder :func:`load` reads.

    Runs ``robots/elastic_quadruped/generate_urdf.py`` (:func:`write_robot` there) on a user's parameters file:
    a TOML file with any subset of the tables of the package's ``parameters.toml`` (missing keys keep the
    paper robot's values), an optional ``[springs]`` table (k_alpha, k_r, r0) and an optional ``[gait]`` table
    (the description's ``gait`` block, checked by :func:`load`; e.g. ``takeoff_feasibility``).

    Args:
        parameters: The user's parameters file.
        out_dir: Folder to write (created).
        name: Robot name (default: ``[robot] name`` of the file, else ``"<folder name>"``).

    Returns:
        The folder, for ``robots.load(folder)``.

    Raises:
        RobotDescriptionError: unreadable or invalid parameters.
    """
    import importlib.util

    spec = importlib.util.spec_from_file_location("_eq_generate_urdf", HERE / "elastic_quadruped" / "generate_urdf.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    try:
        return mod.write_robot(Path(parameters), Path(out_dir), name=name)
    except mod.ParameterFileError as exc:
        raise RobotDescriptionError(str(exc)) from exc
