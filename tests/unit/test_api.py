"""The public API: every name in ``__all__`` resolves, and every error derives from WbcModesError."""

import importlib
import inspect

import pytest

import wbc_modes
from wbc_modes import errors

PUBLIC_MODULES = [
    "wbc_modes",
    "wbc_modes.modes",
    "wbc_modes.errors",
    "wbc_modes.robot",
    "wbc_modes.control",
    "wbc_modes.robot.description",
    "robots",
    "sim",
    "sim.scenarios",
]


@pytest.mark.parametrize("module", PUBLIC_MODULES)
def test_every_name_in_all_resolves(module):
    mod = importlib.import_module(module)
    missing = [name for name in mod.__all__ if not hasattr(mod, name)]
    assert not missing, f"{module}.__all__ names missing attributes: {missing}"
    assert len(set(mod.__all__)) == len(mod.__all__)


def test_one_exception_hierarchy():
    classes = [getattr(errors, n) for n in errors.__all__]
    assert all(inspect.isclass(c) and issubclass(c, wbc_modes.WbcModesError) for c in classes)


def test_library_never_imports_simulator_or_recorder():
    """The library is simulator- and recorder-agnostic: sim/ adapts pybullet and rerun."""
    import pathlib

    root = pathlib.Path(wbc_modes.__file__).parent
    offenders = []
    for path in root.rglob("*.py"):
        text = path.read_text()
        for banned in ("import pybullet", "from pybullet", "import rerun", "from rerun", "import matplotlib"):
            if banned in text:
                offenders.append(f"{path.relative_to(root)}: {banned}")
    assert not offenders, offenders


def test_the_robot_descriptions_are_data_that_import_nothing_of_the_library():
    """robots/ holds the descriptions (and the paper robot's URDF generator); the library reads them
    (wbc_modes.robot.description): the arrow runs one way."""
    import ast
    import pathlib

    import robots

    offenders = []
    for path in pathlib.Path(robots.__file__).parent.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            offenders += [f"{path.name}: {n}" for n in names if n.split(".")[0] in ("wbc_modes", "sim")]
    assert not offenders, offenders


def test_py_typed_marker_ships():
    import pathlib

    assert (pathlib.Path(wbc_modes.__file__).parent / "py.typed").exists()


def test_importing_the_library_does_not_load_the_full_robot_stack():
    import subprocess
    import sys

    code = "import sys, wbc_modes; print('pinocchio' in sys.modules, 'pybullet' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "False"]
