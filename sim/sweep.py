"""Robustness sweeps: a grid of disturbed runs, executed locally or on Dask, summarised as tables and heat maps.

A spec (TOML or JSON) lists the scenarios, energies, seeds and a duration, and *conditions*, each a grid of
named axes over the ``disturbances`` option and the controller's settings (dotted keys, :func:`nest`; keys under
``controller.`` are settings, :func:`run_options`)::

    duration = 5.0
    seeds = [0, 1]
    scenarios = ["trot", "pronk"]
    energies = [10.0, 14.0]

    [[conditions]]
    name = "push_x"
    axes = { "push.impulse_x" = [-2.0, 2.0], "push.phase" = [0.0, 0.5] }
    fixed = { "push.t" = 2.5 }                 # optional; also scenarios / energies / seeds / duration

    [[conditions]]
    name = "no_scuff"                           # an ablation: the scuff reflex removed by name
    axes = { "controller.swing.scuff" = [true, false] }
    fixed = { "ground.terrain" = "heightfield", "ground.rms" = 0.005 }

:func:`expand` turns it into runs (condition × scenario × energy × axes product × seed), each with a stable
``id``.  :func:`run_one` runs one and never raises: a failing run is a row with ``status = "error"`` and its
reason.  :func:`run_sweep` executes the runs not yet in ``OUT/sweep.json`` (a re-run resumes) on a local
process pool or a Dask cluster through one code path, appending each row to the JSON as it arrives (atomic
writes), and writes ``OUT/sweep.md`` and the heat maps ``OUT/<condition>.png``.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import sys
from collections.abc import Callable, Iterable, Mapping
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures import as_completed as cf_as_completed
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import tomllib

from wbc_modes.errors import ParameterError
from wbc_modes.overrides import nest

from .disturbances import Disturbances

__all__ = ["expand", "load_spec", "nest", "parse_spec", "run_one", "run_options", "run_sweep"]

TOP_KEYS = ("name", "description", "notes", "duration", "seeds", "scenarios", "energies", "timeline", "conditions",
            "workers")
COND_KEYS = ("name", "axes", "fixed", "duration", "seeds", "scenarios", "energies", "timeline", "heatmap", "bar",
             "bar_values", "label")
ROW_KEYS = ("mean_speed", "max_abs_pitch_deg", "energy_error_rel", "qp_fallbacks", "strides", "sim_time",
            "actuation_delay_ticks")


# ---------------------------------------------------------------------------------------------- spec
def load_spec(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read and validate a spec file (``.toml`` or ``.json``); see :func:`parse_spec`."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise ParameterError(f"cannot read sweep spec {str(p)!r}: {exc.strerror or exc}") from None
    try:
        data = json.loads(text) if p.suffix == ".json" else tomllib.loads(text)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ParameterError(f"sweep spec {str(p)!r} is not valid {'JSON' if p.suffix == '.json' else 'TOML'}: "
                             f"{exc}") from None
    return parse_spec(data, str(p))


def _list(where: str, value: Any, kind: type | tuple[type, ...], what: str) -> list[Any]:
    if not isinstance(value, list) or not value:
        raise ParameterError(f"{where} must be a non-empty list of {what}, got {value!r}")
    for v in value:
        if isinstance(v, bool) or not isinstance(v, kind) or (isinstance(v, float) and not math.isfinite(v)):
            raise ParameterError(f"{where} must be a list of {what}, got the entry {v!r}")
    return list(value)


def parse_spec(data: Any, source: str = "spec") -> dict[str, Any]:
    """Validate a spec dict: known keys, non-empty lists of the right types, registered scenarios.

    The controller settings (``controller.…`` keys) are checked before any run starts, each axis value with the
    fixed values and the other axes' first values (:func:`wbc_modes.control.settings.with_overrides` on the gait's
    preset): a misspelt setting fails the spec, not every run.  The disturbance values are checked when each run
    starts (a bad one is an error row with its reason, like any other failing run).

    Raises:
        ParameterError: The first problem found, naming the key and the value.
    """
    from sim.scenarios import SCENARIOS

    if not isinstance(data, Mapping):
        raise ParameterError(f"{source}: a sweep spec must be a table, got {type(data).__name__}")
    bad = sorted(k for k in data if k not in TOP_KEYS)
    if bad:
        raise ParameterError(f"{source}: unknown key(s) {bad}; expected some of {list(TOP_KEYS)}")
    base = _common(data, source, required=True)
    conds = data.get("conditions")
    if not isinstance(conds, list) or not conds:
        raise ParameterError(f"{source}: conditions must be a non-empty list of tables, got {conds!r}")
    out = {"name": str(data.get("name", "sweep")), "description": str(data.get("description", "")),
           "notes": data.get("notes"), **base, "conditions": []}
    if out["notes"] is not None and not isinstance(out["notes"], str):
        raise ParameterError(f"{source}: notes must be the path of a markdown file, got {out['notes']!r}")
    if out["notes"] is not None and source != "spec":
        out["notes"] = str(Path(source).parent / out["notes"])
    here = Path(source).parent if source != "spec" else Path(".")
    base["timeline"] = _timeline(data, source, here)
    names = set()
    for i, c in enumerate(conds):
        where = f"{source}: conditions[{i}]"
        if not isinstance(c, Mapping):
            raise ParameterError(f"{where} must be a table, got {c!r}")
        bad = sorted(k for k in c if k not in COND_KEYS)
        if bad:
            raise ParameterError(f"{where}: unknown key(s) {bad}; expected some of {list(COND_KEYS)}")
        name = c.get("name")
        if not isinstance(name, str) or not name.replace("_", "").replace("-", "").isalnum() or name in names:
            raise ParameterError(f"{where}.name must be a unique identifier (letters, digits, _ -), got {name!r}")
        names.add(name)
        axes = c.get("axes", {})
        if not isinstance(axes, Mapping):
            raise ParameterError(f"{where}.axes must be a table of dotted keys -> value lists, got {axes!r}")
        for k, v in axes.items():
            _key(f"{where}.axes", k)
            if not isinstance(v, list) or not v:
                raise ParameterError(f"{where}.axes[{k!r}] must be a non-empty list of values, got {v!r}")
        fixed = c.get("fixed", {})
        if not isinstance(fixed, Mapping):
            raise ParameterError(f"{where}.fixed must be a table of dotted keys -> values, got {fixed!r}")
        for k in fixed:
            _key(f"{where}.fixed", k)
        hm = c.get("heatmap")
        if hm is not None and (not isinstance(hm, list) or len(hm) != 2
                               or any(h not in (*axes, "energy") for h in hm)):
            raise ParameterError(f"{where}.heatmap must name two of its axes or 'energy', got {hm!r}")
        bar = c.get("bar")
        if bar is not None and (isinstance(bar, bool) or not isinstance(bar, (int, float)) or not 0 <= bar <= 1):
            raise ParameterError(f"{where}.bar must be a success rate in [0, 1], got {bar!r}")
        bv = c.get("bar_values")
        if bv is not None and (not isinstance(bv, list) or not bv or not axes):
            raise ParameterError(f"{where}.bar_values must be a non-empty list of values of the first axis, got {bv!r}")
        own = _common(c, where, required=False)
        cond = {"name": name, "label": str(c.get("label", name)), "axes": dict(axes), "fixed": dict(fixed),
                "heatmap": hm, "bar": bar, "bar_values": bv,
                **{k: own.get(k, base[k]) for k in ("duration", "seeds", "scenarios", "energies")},
                "timeline": _timeline(c, where, here) or base["timeline"]}
        if "commands" in cond["scenarios"] and cond["timeline"] is None:
            raise ParameterError(f"{where}: scenario 'commands' needs a timeline (a TOML file, relative to the spec)")
        unknown = sorted(set(cond["scenarios"]) - set(SCENARIOS))
        if unknown:
            raise ParameterError(f"{where}.scenarios: unknown scenario(s) {unknown}; expected some of {sorted(SCENARIOS)}")
        first = {**cond["fixed"], **{k: vs[0] for k, vs in cond["axes"].items()}}
        _check_point(where, first, cond["scenarios"])
        for k, values in cond["axes"].items():  # each axis value, the other axes at their first
            for v in values[1:]:
                _check_point(f"{where} ({k} = {v!r})", {**first, k: v}, cond["scenarios"])
        out["conditions"].append(cond)
    if "workers" in data:
        w = data["workers"]
        if isinstance(w, bool) or not isinstance(w, int) or w < 1:
            raise ParameterError(f"{source}: workers must be an integer >= 1, got {w!r}")
        out["workers"] = w
    return out


def _timeline(d: Mapping[str, Any], where: str, here: Path) -> str | None:
    """The ``timeline`` of a spec or condition: a TOML file of commands (the ``commands`` scenario), relative to
    the spec; its commands are checked now."""
    if "timeline" not in d:
        return None
    tl = d["timeline"]
    if not isinstance(tl, str) or not tl:
        raise ParameterError(f"{where}.timeline must be the path of a TOML timeline, got {tl!r}")
    from sim.scenarios.commands import Timeline

    path = str(here / tl)
    Timeline.load(path)  # refused before any run (TimelineError names the entry)
    return path


def _common(d: Mapping[str, Any], where: str, required: bool) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, kind, what in (("seeds", int, "integers"), ("scenarios", str, "scenario names"),
                            ("energies", (int, float), "energies [J]")):
        if key in d or required:
            if key not in d:
                raise ParameterError(f"{where}: missing key {key!r} ({what})")
            out[key] = _list(f"{where}.{key}", d[key], kind, what)
    if "duration" in d or required:
        dur = d.get("duration")
        if isinstance(dur, bool) or not isinstance(dur, (int, float)) or not math.isfinite(dur) or dur <= 0:
            raise ParameterError(f"{where}.duration must be a time > 0 s, got {dur!r}")
        out["duration"] = float(dur)
    if "energies" in out:
        out["energies"] = [float(e) for e in out["energies"]]
    return out


def run_options(flat: Mapping[str, Any]) -> dict[str, Any]:
    """The scenario options of a grid point's dotted keys: ``controller.…`` are controller settings (the syntax of
    :func:`wbc_modes.control.settings.with_overrides` and ``--set controller.…``), every other key is a path in
    the ``disturbances`` option."""
    tree = nest(flat)
    ctrl = tree.pop("controller", None)
    opts: dict[str, Any] = {"disturbances": tree, "qp_save_dir": None}
    if ctrl is not None:
        opts["controller"] = ctrl
    return opts


def _check_point(where: str, flat: Mapping[str, Any], scenarios: list[str]) -> None:
    """Refuse a grid point whose controller settings cannot apply, before any run starts."""
    try:
        opts = run_options(flat)
        if "controller" in opts:
            if "reduced" in scenarios:
                raise ParameterError("controller settings apply to the full-robot scenarios, not 'reduced'")
            from wbc_modes.control.presets import preset
            from wbc_modes.control.settings import with_overrides

            for gait in sorted({"pronk" if s == "pronk" else "trot" for s in scenarios}):
                with_overrides(preset(gait), opts["controller"])
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None


def _key(where: str, key: Any) -> None:
    if not isinstance(key, str) or not all(part for k in key.split("+") for part in k.split(".")):
        raise ParameterError(f"{where}: {key!r} is not a dotted key such as 'push.impulse_x' "
                             "(or keys joined by '+', which take the same value)")


def expand(spec: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Every run of a parsed spec, in a stable order, each with a content ``id`` (see the module docstring)."""
    runs = []
    for c in spec["conditions"]:
        names = list(c["axes"])
        points = [(scen, energy) for scen in c["scenarios"]
                  for energy in ((None,) if scen == "commands" else c["energies"])]  # a timeline gives the speeds
        for (scen, energy), values in itertools.product(points, itertools.product(*(c["axes"][n] for n in names))):
            axes = dict(zip(names, values))
            for seed in c["seeds"]:
                run = {"condition": c["name"], "scenario": scen, "energy": energy, "seed": int(seed),
                       "duration": c["duration"], "axes": axes, "flat": {**c["fixed"], **axes}}
                keys = ("condition", "scenario", "energy", "seed", "duration", "flat")
                ident = {k: run[k] for k in keys}
                if scen == "commands":  # the run is its timeline's contents, wherever the file is read from
                    run["timeline"] = c["timeline"]
                    ident["timeline"] = hashlib.sha1(Path(c["timeline"]).read_bytes()).hexdigest()[:16]
                text = json.dumps(ident, sort_keys=True, default=str)
                run["id"] = hashlib.sha1(text.encode()).hexdigest()[:16]
                runs.append(run)
    return runs


# ---------------------------------------------------------------------------------------------- one run
def run_one(run: Mapping[str, Any]) -> dict[str, Any]:
    """Run one grid point; never raises: any failure becomes a row with ``status = "error"`` and its reason."""
    row = _error_row(run, "")
    try:
        from sim.runner import Runner
        from sim.scenarios import ScenarioConfig

        opts = run_options(run.get("flat") or {})
        if run.get("timeline") is not None:
            opts["timeline"] = run["timeline"]
        cfg = ScenarioConfig(scenario=str(run["scenario"]),
                             energy=float(run["energy"]) if run.get("energy") is not None else None,
                             duration=float(run["duration"]), seed=int(run["seed"]), options=opts)
        result = None
        try:
            result = Runner(cfg, progress=False, keep_log=False).run()
            s = result.summary
        except Exception as exc:  # noqa: BLE001 - a failing run is a row
            row["error"] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
            return row
        row.update(status="fell" if s.get("fell") else "ok", success=not s.get("fell"), fell=bool(s.get("fell")), error=None,
                   fall_reason=s.get("fall_reason"), recovery_time_s=s.get("recovery_time_s"),
                   recovery_times_s=s.get("recovery_times_s"), pushes=s.get("pushes_applied"),
                   disturbance=s.get("disturbance"), wall_time_s=s.get("wall_time_s"),
                   commit=(s.get("provenance") or {}).get("commit"),
                   **{k: s.get(k) for k in ROW_KEYS})
        if s.get("fell"):
            row["fall_time_s"] = s.get("sim_time")
    except BaseException as exc:
        if isinstance(exc, KeyboardInterrupt):
            raise
        row["error"] = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
    return row


# ---------------------------------------------------------------------------------------------- execution
#: What the local pool's fork server imports once, before it forks a worker: the runner, the scenarios, the
#: controller and the simulator (each worker would otherwise import them again, ≈ 1 s of a short run).
WORKER_PRELOAD = ("sim.runner", "sim.scenarios.robot", "sim.world", "wbc_modes.control.controller")


def _worker_context() -> Any:
    """The local pool's start method: ``forkserver`` where the platform has it (a worker is a fork of a clean
    server process that has imported :data:`WORKER_PRELOAD`, not of the parent: no state shared with the
    parent, as with ``spawn``), else ``spawn``."""
    try:
        ctx = get_context("forkserver")
    except ValueError:  # pragma: no cover - e.g. Windows
        return get_context("spawn")
    ctx.set_forkserver_preload(list(WORKER_PRELOAD))
    return ctx


class _Local:
    """The local backend: a process pool whose workers share no state with the parent (:func:`_worker_context`)."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self.pool = ProcessPoolExecutor(max_workers=workers, mp_context=_worker_context())

    def submit(self, fn: Callable[..., Any], arg: Any) -> Future:
        return self.pool.submit(fn, arg)

    def as_completed(self, futures: Iterable[Any]) -> Iterable[Any]:
        return cf_as_completed(list(futures))

    def restart(self) -> None:
        self.pool.shutdown(wait=False, cancel_futures=True)
        self.pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=_worker_context())

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


class _Dask:
    """The Dask backend: a ``distributed.Client`` on ``address``, or on a LocalCluster for ``"local"``."""

    def __init__(self, address: str, workers: int) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ParameterError("--dask needs dask[distributed]: pip install 'dask[distributed]'") from None
        self.cluster = None
        if address == "local":
            self.cluster = LocalCluster(n_workers=max(1, min(workers, 2)), threads_per_worker=1, processes=True,
                                        dashboard_address=None, silence_logs=40)
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(address, timeout=20)
            except (OSError, TimeoutError, ValueError) as exc:
                raise ParameterError(f"cannot connect to the Dask scheduler {address!r}: {exc}") from None

    def submit(self, fn: Callable[..., Any], arg: Any) -> Any:
        return self.client.submit(fn, arg, pure=False)

    def as_completed(self, futures: Iterable[Any]) -> Iterable[Any]:
        from distributed import as_completed

        return as_completed(list(futures))

    def restart(self) -> None:
        pass

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _load_rows(path: Path) -> dict[str, dict[str, Any]]:
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text())
        rows = data["rows"]
        return {str(r["id"]): r for r in rows}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ParameterError(f"cannot resume from {str(path)!r}: not a sweep result ({type(exc).__name__}: {exc}); "
                             "expected a JSON object with 'rows' (move it away to start afresh)") from None


def run_sweep(spec: Mapping[str, Any], out: str | os.PathLike[str], *, workers: int | None = None,
              dask: str | None = None, progress: bool | None = None,
              run_fn: Callable[[Mapping[str, Any]], dict[str, Any]] = run_one,
              report: str | os.PathLike[str] | None = None, refresh: bool = False) -> dict[str, Any]:
    """Run every not yet finished run of a parsed spec and write the JSON, markdown and heat maps.

    Args:
        spec: A parsed spec (:func:`parse_spec`). out: Output folder.
        workers: Local worker processes (default: the spec's ``workers``, else the CPU count).
        dask: A Dask scheduler address, or ``"local"`` for a LocalCluster; ``None``: the local pool.
        progress: Show a tqdm bar (``None``: on a terminal).
        run_fn: The function run per grid point (importable by the workers; :func:`run_one`).
        report: Also write the markdown report here (figure links relative to it).
        refresh: Also re-run the finished runs that the code at hand did not make (their row's ``commit`` is not
            :func:`sim.provenance.code_commit`): a report regenerated for today's code, resumable like a first
            run (the rows already made by this code are kept).

    Returns:
        ``{"json": path, "markdown": path, "figures": [...], "rows": [...], "ran": n}``.
    """
    from sim.robustness import write_report
    from sim.runner import write_json

    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    path = outdir / "sweep.json"
    runs = expand(spec)
    done = _load_rows(path)
    if refresh:
        from sim.provenance import code_commit

        here = code_commit()
        done = {k: r for k, r in done.items() if r.get("commit") == here}
    todo = [r for r in runs if r["id"] not in done]
    n_workers = int(workers or spec.get("workers") or os.cpu_count() or 1)
    if n_workers < 1:
        raise ParameterError(f"workers must be >= 1, got {n_workers}")

    order = {r["id"]: i for i, r in enumerate(runs)}

    def save() -> None:  # grid order; rows of runs not in this spec are kept, after them
        rows = sorted(done.values(), key=lambda r: order.get(str(r.get("id")), len(order)))
        write_json(path, {"spec": dict(spec), "rows": rows})

    ran = 0

    def record(run: Mapping[str, Any], row: dict[str, Any]) -> None:  # a finished run: kept, saved, counted
        nonlocal ran
        ran += 1
        done[str(run["id"])] = row
        save()
        if bar is not None:
            bar.update(1)

    bar = None
    # a point whose disturbances cannot be built is an error row at once (the worker would raise the same):
    # no worker is started for it
    for run in list(todo):
        try:
            Disturbances.from_options(run_options(run.get("flat") or {})["disturbances"])
        except ParameterError as exc:
            todo.remove(run)
            record(run, _error_row(run, f"{type(exc).__name__}: {exc}"))
    if todo:
        backend: Any = _Dask(dask, min(n_workers, len(todo))) if dask else _Local(min(n_workers, len(todo)))
        bar = _bar(len(todo), progress)
        try:
            pending = {backend.submit(run_fn, r): r for r in todo}
            crashed: list[dict[str, Any]] = []
            for fut in backend.as_completed(list(pending)):
                run = pending.pop(fut)
                try:
                    row = fut.result()
                except BrokenProcessPool:  # a worker died: every pending run is retried alone below
                    crashed.append(run)
                    continue
                except Exception as exc:  # noqa: BLE001 - e.g. a Dask worker lost
                    row = _error_row(run, f"{type(exc).__name__}: {exc}")
                record(run, row)
            for run in crashed:  # one at a time in a fresh pool, so a crashing run is found alone
                backend.restart()
                try:
                    row = backend.submit(run_fn, run).result()
                except BrokenProcessPool as exc:
                    row = _error_row(run, f"worker process crashed: {exc}")
                except Exception as exc:  # noqa: BLE001
                    row = _error_row(run, f"{type(exc).__name__}: {exc}")
                record(run, row)
        finally:
            if bar is not None:
                bar.close()
            backend.close()
    save()
    rows = [done[r["id"]] for r in runs]
    written = write_report(spec, rows, outdir, None if report is None else Path(report))
    return {"json": path, "rows": rows, "ran": ran, **written}


def _error_row(run: Mapping[str, Any], reason: str) -> dict[str, Any]:
    row = {k: run.get(k) for k in ("id", "condition", "scenario", "energy", "seed", "duration", "axes")}
    return {**row, "status": "error", "success": False, "fell": None, "fall_reason": None,
            "recovery_time_s": None, "error": " ".join(reason.split())}


def _bar(total: int, progress: bool | None) -> Any:
    if progress is False or (progress is None and not sys.stderr.isatty()):
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        return None
    return tqdm(total=total, unit="run", desc="sweep", file=sys.stderr)
