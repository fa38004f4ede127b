#!/usr/bin/env python3
"""Generate ``elastic_quadruped.urdf`` from ``parameters.toml`` (paper §VI, Fig. 9, Table II).

Usage::

    .venv/bin/python robots/elastic_quadruped/generate_urdf.py          # rewrite the URDF next to this file
    .venv/bin/python robots/elastic_quadruped/generate_urdf.py --check  # exit 1 if the URDF is stale
    .venv/bin/python robots/elastic_quadruped/generate_urdf.py --params my.toml --out my_robot
        # a user's variant: URDF + description.json in my_robot/, loaded by robots.load("my_robot")

A user's parameters file holds any subset of the tables and keys of ``parameters.toml`` (the others keep the
paper robot's values, unknown keys are an error), e.g. a 20 % heavier trunk and longer shanks::

    [trunk]
    mass = 1.5
    [shank]
    length = 0.14

plus an optional ``[springs]`` table (``k_alpha`` [N m/rad], ``k_r`` [N/m], ``r0`` [m]) for the description's
default springs (otherwise Table I's; ``wbc-modes design --robot my_robot`` proposes some) and an optional
``[gait]`` table, the description's ``gait`` block (e.g. ``takeoff_feasibility = true``, which
``wbc-modes design --check`` proposes).

The URDF is never edited by hand.  Its kinematic tree (all lengths in metres, angles in radians)::

    planar_world ─base_x (prismatic, +x)→ base_x_link ─base_z (prismatic, +z)→ base_z_link
        ─base_pitch (revolute, axis -y: φ > 0 nose up)→ trunk
    trunk ─{leg}_shoulder_fixed→ {leg}_shoulder  (at x = ±a, y = ±w)
        ─{leg}_hip (revolute, -y)→ {leg}_thigh ─{leg}_knee (revolute, -y, at z = -l)→ {leg}_shank
        ─{leg}_foot_fixed (at z = -l)→ {leg}_foot

The root ``planar_world`` is fixed to the world by the loaders (Pinocchio: fixed-base model, PyBullet:
``useFixedBase=True``), so ``q = [x, z, φ, joints...]`` in both, and ``(x, z, φ)`` is the pose of the
trunk frame, whose origin is the CoM of the trunk and of its four shoulder links.  Every link carries an
explicit ``<inertial>``: the virtual base links and the feet have zero mass (PyBullet would otherwise give
them 1 kg).  Legs are built by one function from the leg's name; no leg is written out by hand.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import sys
from pathlib import Path
from typing import Any

import tomllib

HERE = Path(__file__).resolve().parent
PARAMETERS = HERE / "parameters.toml"
URDF = HERE / "elastic_quadruped.urdf"
DESCRIPTION = HERE / "description.json"

#: Legs in description order: name -> (end sign: front +1 / hind -1, side sign: left +1 / right -1).
LEGS: dict[str, tuple[int, int]] = {"FL": (1, 1), "FR": (1, -1), "HL": (-1, 1), "HR": (-1, -1)}
AXIS = "0 -1 0"  # every revolute joint: counter-clockwise positive with x right, z up


def _f(v: float) -> str:
    """Format a float reproducibly (the committed URDF is compared byte for byte)."""
    return repr(float(v))


def _vec(*v: float) -> str:
    return " ".join(_f(x) for x in v)


def _inertial(mass: float, ixx: float, iyy: float, izz: float, xyz: tuple[float, float, float] = (0, 0, 0)) -> str:
    return (
        "    <inertial>\n"
        f'      <origin xyz="{_vec(*xyz)}" rpy="0 0 0"/>\n'
        f'      <mass value="{_f(mass)}"/>\n'
        f'      <inertia ixx="{_f(ixx)}" ixy="0.0" ixz="0.0" iyy="{_f(iyy)}" iyz="0.0" izz="{_f(izz)}"/>\n'
        "    </inertial>\n"
    )


def _massless_link(name: str, extra: str = "") -> str:
    return f'  <link name="{name}">\n{_inertial(0.0, 0.0, 0.0, 0.0)}{extra}  </link>\n'


def _joint(name: str, kind: str, parent: str, child: str, xyz: tuple[float, float, float],
           axis: str | None = None, limits: tuple[float, float] | None = None, effort: float = 0.0,
           velocity: float = 0.0) -> str:
    s = f'  <joint name="{name}" type="{kind}">\n'
    s += f'    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
    s += f'    <origin xyz="{_vec(*xyz)}" rpy="0 0 0"/>\n'
    if axis is not None:
        s += f'    <axis xyz="{axis}"/>\n'
    if limits is not None:
        s += (f'    <limit lower="{_f(limits[0])}" upper="{_f(limits[1])}" effort="{_f(effort)}" '
              f'velocity="{_f(velocity)}"/>\n')
        s += '    <dynamics damping="0.0" friction="0.0"/>\n'
    s += "  </joint>\n"
    return s


def _cylinder_visual(length: float, radius: float, rgba: str) -> str:
    return (
        "    <visual>\n"
        f'      <origin xyz="0 0 {_f(-length / 2)}" rpy="0 0 0"/>\n'
        f'      <geometry><cylinder length="{_f(length)}" radius="{_f(radius)}"/></geometry>\n'
        f'      <material name="leg"><color rgba="{rgba}"/></material>\n'
        "    </visual>\n"
    )


def _sphere(radius: float, xyz: tuple[float, float, float], collision: bool, rgba: str = "0.1 0.1 0.1 1") -> str:
    s = "    <visual>\n" if not collision else "    <collision>\n"
    s += f'      <origin xyz="{_vec(*xyz)}" rpy="0 0 0"/>\n'
    s += f'      <geometry><sphere radius="{_f(radius)}"/></geometry>\n'
    if not collision:
        s += f'      <material name="foot"><color rgba="{rgba}"/></material>\n'
    s += "    </visual>\n" if not collision else "    </collision>\n"
    return s


def _leg(name: str, end: int, side: int, p: dict[str, Any]) -> str:
    """All links and joints of one leg (shoulder, thigh, shank, foot)."""
    sh, th, sk, ft, jt = p["shoulder"], p["thigh"], p["shank"], p["foot"], p["joints"]
    knee_limits = jt["front_knee_limits"] if end > 0 else jt["hind_knee_limits"]
    hip_xyz = (end * sh["hip_x"], side * sh["hip_y"], 0.0)
    out = [f"  <!-- leg {name} -->\n"]
    out.append(_joint(f"{name}_shoulder_fixed", "fixed", "trunk", f"{name}_shoulder", hip_xyz))
    out.append(
        f'  <link name="{name}_shoulder">\n{_inertial(sh["mass"], sh["ixx"], sh["iyy"], sh["izz"])}'
        f'{_sphere(0.02, (0, 0, 0), False, "0.3 0.3 0.3 1")}  </link>\n'
    )
    out.append(_joint(f"{name}_hip", "revolute", f"{name}_shoulder", f"{name}_thigh", (0, 0, 0), AXIS,
                      tuple(jt["hip_limits"]), jt["hip_effort"], jt["velocity"]))
    out.append(
        f'  <link name="{name}_thigh">\n'
        f'{_inertial(th["mass"], th["ixx"], th["iyy"], th["izz"], (0, 0, -th["length"] / 2))}'
        f'{_cylinder_visual(th["length"], th["visual_radius"], "0.2 0.4 0.8 1")}  </link>\n'
    )
    out.append(_joint(f"{name}_knee", "revolute", f"{name}_thigh", f"{name}_shank", (0, 0, -th["length"]),
                      AXIS, tuple(knee_limits), jt["knee_effort"], jt["velocity"]))
    out.append(
        f'  <link name="{name}_shank">\n'
        f'{_inertial(sk["mass"], sk["ixx"], sk["iyy"], sk["izz"], (0, 0, -sk["length"] / 2))}'
        f'{_cylinder_visual(sk["length"], sk["visual_radius"], "0.8 0.4 0.2 1")}'
        f'{_sphere(sk["knee_collision_radius"], (0, 0, 0), True)}  </link>\n'
    )
    out.append(_joint(f"{name}_foot_fixed", "fixed", f"{name}_shank", f"{name}_foot", (0, 0, -sk["length"])))
    r = ft["collision_radius"]
    out.append(_massless_link(f"{name}_foot", _sphere(r, (0, 0, 0), False) + _sphere(r, (0, 0, 0), True)))
    return "".join(out)


def build_urdf(p: dict[str, Any]) -> str:
    """The URDF text for the parameters ``p`` (the parsed ``parameters.toml``)."""
    tr, base = p["trunk"], p["base"]
    bx = tr["collision_box"]
    box = f'<box size="{_vec(*bx)}"/>'
    s = ['<?xml version="1.0"?>\n',
         "<!-- GENERATED by robots/elastic_quadruped/generate_urdf.py from parameters.toml: do not edit. -->\n",
         f'<robot name="{p["robot"]["name"]}">\n',
         _massless_link("planar_world"),
         _joint("base_x", "prismatic", "planar_world", "base_x_link", (0, 0, 0), "1 0 0",
                tuple(base["x_limits"]), 0.0, 100.0),
         _massless_link("base_x_link"),
         _joint("base_z", "prismatic", "base_x_link", "base_z_link", (0, 0, 0), "0 0 1",
                tuple(base["z_limits"]), 0.0, 100.0),
         _massless_link("base_z_link"),
         _joint("base_pitch", "revolute", "base_z_link", "trunk", (0, 0, 0), AXIS,
                tuple(base["pitch_limits"]), 0.0, 100.0),
         (f'  <link name="trunk">\n{_inertial(tr["mass"], tr["ixx"], tr["iyy"], tr["izz"])}'
          f'    <visual>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n      <geometry>{box}</geometry>\n'
          f'      <material name="trunk"><color rgba="0.7 0.7 0.7 1"/></material>\n    </visual>\n'
          f'    <collision>\n      <origin xyz="0 0 0" rpy="0 0 0"/>\n      <geometry>{box}</geometry>\n'
          f"    </collision>\n  </link>\n")]
    for name, (end, side) in LEGS.items():
        s.append(_leg(name, end, side, p))
    s.append("</robot>\n")
    return "".join(s)


def load_parameters(path: Path = PARAMETERS) -> dict[str, Any]:
    """Parse the parameter file."""
    with open(path, "rb") as fh:
        return tomllib.load(fh)


class ParameterFileError(ValueError):
    """A user's parameters file is unreadable or invalid (``robots`` re-raises it as RobotDescriptionError)."""


def merge_parameters(user: dict[str, Any], base: dict[str, Any] | None = None) -> dict[str, Any]:
    """``base`` (default: the package's parameters) with the tables and keys of ``user`` replaced.

    Raises:
        ParameterFileError: a table or key that ``parameters.toml`` does not have (but ``[springs]``), a
            value of another type, or a non-positive mass, inertia or length.
    """
    out = copy.deepcopy(base if base is not None else load_parameters())
    for table, values in user.items():
        if table in ("springs", "gait"):
            continue
        if table not in out or not isinstance(values, dict):
            raise ParameterFileError(f"unknown table [{table}]; tables are {sorted(out)}, [springs] and [gait]")
        for key, value in values.items():
            if key not in out[table]:
                raise ParameterFileError(f"unknown key {key!r} in [{table}]; keys are {sorted(out[table])}")
            old = out[table][key]
            if isinstance(old, (int, float)) and not isinstance(old, bool):
                if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                    raise ParameterFileError(f"[{table}] {key} must be a finite number, got {value!r}")
                if (key in ("mass", "length") or key.startswith("i")) and value <= 0 and table != "joints":
                    raise ParameterFileError(f"[{table}] {key} must be > 0, got {value!r}")
            elif type(value) is not type(old):
                raise ParameterFileError(f"[{table}] {key} must be like {old!r}, got {value!r}")
            out[table][key] = value
    return out


def description_for(p: dict[str, Any], urdf_name: str, springs: dict[str, float] | None = None,
                    gait: dict[str, Any] | None = None) -> dict[str, Any]:
    """The ``description.json`` of the robot of parameters ``p`` (the package's, with masses, limits and springs
    of ``p``), with the ``gait`` block given (its keys are the description's ``gait`` entries, e.g.
    ``takeoff_feasibility`` from ``wbc-modes design --check``; ``load`` checks them)."""
    with open(DESCRIPTION) as fh:
        d = json.load(fh)
    legs = p["shoulder"]["mass"] + p["thigh"]["mass"] + p["shank"]["mass"]
    d.update(
        name=p["robot"]["name"], urdf=urdf_name, total_mass=p["trunk"]["mass"] + 4 * legs,
        foot_radius=p["foot"]["collision_radius"],
        torque_limits={"hip": p["joints"]["hip_effort"], "knee": p["joints"]["knee_effort"]},
        comment=f"GENERATED by robots/elastic_quadruped/generate_urdf.py: a variant of the paper's elastic "
                f"quadruped ({d['comment']})",
    )
    # Table I's rounded values and the paper's gait energies belong to the paper's robot; a variant's come from
    # its URDF and springs (wbc_modes.gaits.library_for)
    d.pop("reduced_model", None)
    d.pop("gait", None)
    if springs is not None:
        bad = sorted(set(springs) ^ {"k_alpha", "k_r", "r0"})
        if bad or not all(isinstance(v, (int, float)) and v > 0 for v in springs.values()):
            raise ParameterFileError(f"[springs] needs positive k_alpha, k_r, r0 only, got {springs!r}")
        d["springs"] = {k: float(springs[k]) for k in ("k_alpha", "k_r", "r0")}
    if gait is not None:
        if not isinstance(gait, dict):
            raise ParameterFileError(f"[gait] must be a table, got {gait!r}")
        d["gait"] = dict(gait)
    return d


def write_robot(parameters: Path, out_dir: Path, name: str | None = None) -> Path:
    """Write ``<name>.urdf`` and ``description.json`` of a user's variant into ``out_dir`` (created).

    Args:
        parameters: The user's parameters file (see the module docstring).
        out_dir: The user's folder; ``robots.load(out_dir)`` loads it.
        name: Robot name (default: ``[robot] name`` of the file, else the folder's name).

    Returns:
        ``out_dir``.

    Raises:
        ParameterFileError: unreadable or invalid parameters (the library's
            ``wbc_modes.robot.description.generate_elastic_quadruped`` raises it as a RobotDescriptionError).
    """
    try:
        user = load_parameters(Path(parameters))
        if name is None:
            name = str(user.get("robot", {}).get("name", Path(out_dir).name))
        user = {**user, "robot": {"name": name}}
        p = merge_parameters(user)
        desc = description_for(p, f"{name}.urdf", user.get("springs"), user.get("gait"))
    except (OSError, tomllib.TOMLDecodeError, ParameterFileError) as exc:
        raise ParameterFileError(f"parameters file {str(parameters)!r}: {exc}") from exc
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{name}.urdf").write_text(build_urdf(p))
    (out / "description.json").write_text(json.dumps(desc, indent=2) + "\n")
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only check that the committed URDF is up to date")
    ap.add_argument("--params", type=Path, default=None, help="a user's parameters file (with --out)")
    ap.add_argument("--out", type=Path, default=None, help="folder for the user's URDF + description.json")
    ap.add_argument("--name", default=None, help="robot name (default: [robot] name, else the folder name)")
    args = ap.parse_args(argv)
    if (args.params is None) != (args.out is None) or (args.params is not None and args.check):
        ap.error("--params and --out go together (and not with --check)")
    if args.params is not None:
        try:
            out = write_robot(args.params, args.out, args.name)
        except (ParameterFileError, OSError) as exc:
            print(f"{Path(__file__).name}: error: {exc}", file=sys.stderr)
            return 2
        print(f"wrote {out / 'description.json'} (load it with wbc_modes.robot.description.load({str(out)!r}))")
        return 0
    text = build_urdf(load_parameters())
    if args.check:
        ok = URDF.exists() and URDF.read_text() == text
        print(f"{URDF.name}: {'up to date' if ok else 'STALE: run generate_urdf.py'}")
        return 0 if ok else 1
    URDF.write_text(text)
    print(f"wrote {URDF}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
