"""The robot descriptions: data only — one folder per robot with its ``description.json`` (a URDF plus the
metadata a controller needs), a README and, where designed, its ``spring_design.json``.

They are read by :func:`wbc_modes.robot.description.load` (by name: a folder here; or by path: a user's
folder), which validates them against the URDF.  ``elastic_quadruped/generate_urdf.py`` writes the paper
robot's URDF (and a user's variant of it) from a parameters file.  Nothing here imports the library.
"""

from pathlib import Path

__all__ = ["HERE"]

#: This folder: one sub-folder per robot.
HERE = Path(__file__).resolve().parent
