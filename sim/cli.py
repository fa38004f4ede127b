"""``wbc-modes``: compute eigenmanifolds, print the gait table, run scenarios, make the paper's figures.

Run ``wbc-modes --help`` (or ``wbc-modes COMMAND --help``) for the usage; :data:`USAGE` is the text
the README shows.  Every user error (unknown scenario or robot, non-finite or out-of-range energy /
speed, unwritable path...) ends with exactly one line ``wbc-modes: error: ...`` on stderr and exit
code 2; Ctrl-C ends with exit code 130 after the recording and summary are saved.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from wbc_modes.errors import ParameterError, WbcModesError

__all__ = ["EXIT_FAILED", "EXIT_INTERRUPTED", "EXIT_OK", "EXIT_USAGE", "USAGE", "build_parser", "main"]

PROG = "wbc-modes"
EXIT_OK = 0
#: A step that ran but did not fully succeed (a figure module missing or failing).
EXIT_FAILED = 1
#: Bad input or a library error: one line on stderr.
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

DEFAULT_OUTDIR = Path("logs")
_KNOWN_ROBOTS = ("elastic_quadruped", "solo8")

USAGE = """\
wbc-modes demo     [--outdir logs] [--duration T]
        the main job: a 20 s trot at 14 J on the full robot, recorded to logs/trot.rrd,
        summary logs/trot.json, all figures to logs/
wbc-modes modes    [--mode swing|vertical|rotational|all] [--energy-range 8.8 20] [--no-plots] [--outdir logs]
        compute (and cache) the eigenmanifolds, print their report, plot Figs 3-4
wbc-modes plan     [--energies E ...] [--num 12] [--mu 1.0] [--direction 1|-1] [--json PATH]
        print the gait table: E, touch-down state, attack angles/lengths, stance/flight time, speed
wbc-modes run SCENARIO   (reduced | trot | pronk | speed-change | commands | ...)
        [--energy E | --speed V] [--duration T] [--robot NAME|PATH] [--direction 1|-1] [--timeline FILE.toml]
        [--seed N] [--record logs/NAME.rrd | --no-record] [--json PATH] [--plots] [--dump-log PATH.npz]
        [--option KEY=VALUE ...] [--set DOTTED.KEY=VALUE ...] [--progress | --no-progress] [--outdir logs]
        run one scenario (--set controller.swing.kp=6, --set controller.swing.scuff=null); --speed goes through the planner's inverse map speed -> energy;
        default recording logs/<scenario>.rrd and summary logs/<scenario>.json;
        commands --timeline FILE.toml runs a timeline of commands (stand, gait, speed, direction, stop), by
        default until its last command + 4 s, and also writes the figure logs/commands_speed.png
wbc-modes figures  [--outdir logs] [--only modes,planning,robot]
        every paper figure at once (Figs 3, 4, 6, 7, 8 and 10, 11, 13, 14) as PNGs
wbc-modes design   --robot NAME|PATH --speeds VMIN VMAX [--mu 0.8] [--json PATH] [--plot PATH.png]
                   [--grid 2] [--max-evaluations 24] [--n-final 3]
        choose the springs k_alpha, k_r, r0 for a speed range (paper §III): constraint margins, speed map,
        the description's own springs as the reference; an impossible request names the binding constraint
wbc-modes settings trot|pronk [--variant default] [--energy E] [--option controller={...}] [--set swing.kp=6]
        every user-facing controller setting of a preset: value, class default, unit, type, and their count
wbc-modes sweep SPEC.toml|SPEC.json  [--out DIR] [--workers N] [--dask ADDRESS|local] [--report PATH.md] [--refresh]
        [--no-progress]
        a robustness grid (scenario x energy x disturbance x seed) on local processes or Dask; writes
        DIR/sweep.json (a re-run resumes it), DIR/sweep.md and success heat maps DIR/<condition>.png
Open a recording with:  rerun logs/trot.rrd   (viewer of the pinned rerun-sdk 0.41.0)
Exit codes: 0 ok, 1 partly failed (e.g. a figure module missing), 2 bad input / error, 130 interrupted.
"""


# ------------------------------------------------------------------------------------------- argparse
class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors become one line (no usage dump)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sub = self.prog[len(PROG) :].strip()
        hint = f" (see '{PROG} {sub + ' ' if sub else ''}--help')"
        raise _UsageError(f"{sub + ': ' if sub else ''}{message}{hint}")


def _finite_float(name: str) -> Any:
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"{name} must be finite, got {text!r}")
        return v

    parse.__name__ = name
    return parse


def _direction(text: str) -> int:
    if text in ("1", "+1", "forward"):
        return 1
    if text in ("-1", "backward"):
        return -1
    raise argparse.ArgumentTypeError(f"direction must be 1 (forward) or -1 (backward), got {text!r}")


def _option(text: str) -> tuple[str, Any]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"option must look like KEY=VALUE, got {text!r}")
    key, value = text.split("=", 1)
    try:
        parsed = json.loads(value)
    except json.JSONDecodeError:
        parsed = value
    return key.strip(), parsed


def _run_options_help() -> str:
    """The full-robot scenarios' options table of ``run --help``, from :class:`sim.scenarios.options.RobotOptions`."""
    import textwrap

    from sim.scenarios.options import option_rows

    rows = option_rows()
    lines = ["options of trot, pronk, speed-change and commands (--option KEY=VALUE, --set KEY=VALUE or --set KEY.SUB=VALUE;",
             "VALUE as JSON where it parses):", ""]
    for r in rows:
        head = f"  {r.name:<22} {r.type:<28} default {r.default}" + (f"  [{r.unit}]" if r.unit else "")
        lines.append(head)
        lines += textwrap.wrap(r.doc, width=100, initial_indent=" " * 6, subsequent_indent=" " * 6)
    lines += ["", "controller settings: wbc-modes settings trot|pronk (every one with value, default, unit, type)."]
    return "\n".join(lines)


def _assignment(text: str) -> tuple[str, Any]:
    from wbc_modes.overrides import parse_assignment

    try:
        return parse_assignment(text)
    except ParameterError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``wbc-modes``."""
    p = _Parser(
        prog=PROG,
        description="Whole-body control of elastic legged robots on their nonlinear modes.",
        epilog=USAGE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action="store_true", help="print versions and exit")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    d = sub.add_parser("demo", help="the main job: run, record, summarise and make every figure")
    d.add_argument("--outdir", type=Path, default=DEFAULT_OUTDIR, help="output folder (default: logs)")
    d.add_argument(
        "--duration",
        type=_finite_float("duration"),
        default=None,
        help="simulated time [s] (default: the scenario's)",
    )
    d.add_argument("--no-figures", action="store_true", help="skip the figures")
    d.add_argument("--progress", dest="progress", action="store_true", default=None)
    d.add_argument("--no-progress", dest="progress", action="store_false")
    d.set_defaults(func=_cmd_demo)

    m = sub.add_parser("modes", help="compute, cache and plot the eigenmanifolds")
    m.add_argument("--mode", default="swing", help="swing | vertical | rotational | all (default: swing)")
    m.add_argument(
        "--energy-range",
        nargs=2,
        type=_finite_float("energy"),
        default=None,
        metavar=("LO", "HI"),
        help="energy range [J] (default: 8.8 20)",
    )
    m.add_argument("--no-cache", action="store_true", help="recompute even if cached")
    m.add_argument("--no-plots", action="store_true", help="do not plot Figs 3-4")
    m.add_argument("--outdir", type=Path, default=DEFAULT_OUTDIR)
    m.set_defaults(func=_cmd_modes)

    pl = sub.add_parser("plan", help="print the gait table")
    pl.add_argument(
        "--energies",
        nargs="+",
        type=_finite_float("energy"),
        default=None,
        metavar="E",
        help="energies [J] (default: --num values spread over the range)",
    )
    pl.add_argument("--num", type=int, default=12, help="number of energies (default: 12)")
    pl.add_argument("--mu", type=_finite_float("mu"), default=1.0, help="friction coefficient (default: 1.0)")
    pl.add_argument("--direction", type=_direction, default=1)
    pl.add_argument("--json", type=Path, default=None, help="also write the table as JSON")
    pl.set_defaults(func=_cmd_plan)

    r = sub.add_parser("run", help="run one scenario", epilog=_run_options_help(),
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    from sim.scenarios import SCENARIOS

    r.add_argument("scenario", help=" | ".join(SCENARIOS))
    g = r.add_mutually_exclusive_group()
    g.add_argument("--energy", type=float, default=None, metavar="E", help="desired energy E^d [J]")
    g.add_argument(
        "--speed", type=float, default=None, metavar="V", help="desired speed [m/s] (planner's inverse map)"
    )
    r.add_argument(
        "--duration", type=float, default=None, metavar="T", help="simulated time [s] (default: 10)"
    )
    r.add_argument(
        "--robot", default=None, metavar="NAME|PATH",
        help="robot description: a name, or a folder with description.json (default: elastic_quadruped)",
    )
    r.add_argument(
        "--direction", type=_direction, default=1, metavar="1|-1", help="forward (1) or backward (-1)"
    )
    r.add_argument("--seed", type=int, default=0, metavar="N", help="random seed (default: 0)")
    r.add_argument("--timeline", type=Path, default=None, metavar="FILE.toml",
                   help="scenario commands: the timeline of commands (default --duration: its last t + 4 s)")
    rec = r.add_mutually_exclusive_group()
    rec.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="PATH.rrd",
        help="recording path (default: OUTDIR/<scenario>.rrd)",
    )
    rec.add_argument("--no-record", action="store_true", help="do not record")
    r.add_argument(
        "--json",
        type=Path,
        default=None,
        metavar="PATH",
        help="summary path (default: OUTDIR/<scenario>.json)",
    )
    r.add_argument("--plots", action="store_true", help="also plot every channel group to OUTDIR")
    r.add_argument("--dump-log", type=Path, default=None, metavar="PATH.npz", help="write the in-memory log")
    r.add_argument(
        "--option",
        type=_option,
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="scenario-specific option (VALUE parsed as JSON if it can be)",
    )
    r.add_argument("--set", dest="set", type=_assignment, action="append", default=[], metavar="DOTTED.KEY=VALUE",
                   help="an option or setting by its dotted path, e.g. --set controller.swing.kp=6, "
                        "--set controller.swing.scuff=null, --set disturbances.push.impulse_x=1.5 "
                        "(merged into the --option values; VALUE as JSON if it can be)")
    r.add_argument("--outdir", type=Path, default=DEFAULT_OUTDIR, help="output folder (default: logs)")
    r.add_argument(
        "--progress",
        dest="progress",
        action="store_true",
        default=None,
        help="always show a progress bar (default: on a terminal, for long runs)",
    )
    r.add_argument("--no-progress", dest="progress", action="store_false")
    r.set_defaults(func=_cmd_run)

    f = sub.add_parser("figures", help="every paper figure at once")
    f.add_argument("--outdir", type=Path, default=DEFAULT_OUTDIR)
    f.add_argument("--only", default=None, help="comma-separated subset of: modes,planning,robot")
    f.set_defaults(func=_cmd_figures)

    ds = sub.add_parser("design", help="choose the springs k_alpha, k_r, r0 for a speed range (paper §III)")
    ds.add_argument("--robot", required=True, metavar="NAME|PATH",
                    help="robot name, or a folder with description.json / the JSON file")
    ds.add_argument("--speeds", nargs=2, type=_finite_float("speed"), required=True, metavar=("VMIN", "VMAX"),
                    help="speed range [m/s] the gait must span")
    ds.add_argument("--mu", type=_finite_float("mu"), default=0.8, help="friction coefficient (default: 0.8)")
    ds.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the result as JSON")
    ds.add_argument("--plot", type=Path, default=None, metavar="PATH.png", help="speed maps and margins figure")
    from wbc_modes.design.types import DesignSettings

    budget = DesignSettings()
    ds.add_argument("--grid", type=_positive_int, default=budget.grid, metavar="N",
                    help=f"search grid points per spring variable (N³ evaluations; default: {budget.grid})")
    ds.add_argument("--max-evaluations", type=_positive_int, default=budget.max_evaluations, metavar="N",
                    help=f"search evaluations in all, grid + Nelder-Mead (default: {budget.max_evaluations})")
    ds.add_argument("--n-final", type=_positive_int, default=budget.n_final, metavar="N",
                    help=f"best designs of the search checked at full accuracy (default: {budget.n_final})")
    ds.add_argument("--check", action="store_true",
                    help="also run the design on the full robot at the range's ends and middle: the trot with the "
                         "trot preset's take-off rules and with the feasibility take-off added, the pronk with its "
                         "preset; propose the robot's gait.takeoff_feasibility (sim/design_check.py; 9 runs, about "
                         "30 s)")
    ds.add_argument("--check-duration", type=_finite_float("check duration"), default=6.0, metavar="T",
                    help="simulated time of each --check run [s] (default: 6)")
    ds.set_defaults(func=_cmd_design)

    st = sub.add_parser("settings", help="print every user-facing controller setting: value, default, unit, type")
    st.add_argument("gait", choices=("trot", "pronk"), help="the gait's preset")
    st.add_argument("--variant", default="default", help="the preset's variant (default: default)")
    st.add_argument("--robot", default="elastic_quadruped", metavar="NAME|PATH",
                    help="the robot the preset is made for: its weight, swing hold, take-off and landing rules, and "
                         "the plans its swing settings follow (default: elastic_quadruped)")
    st.add_argument("--energy", type=_finite_float("energy"), default=None, metavar="E",
                    help="the energy whose swing settings the schedule gives [J] (default: the robot's default)")
    st.add_argument("--option", action="append", type=_option, default=[], metavar="KEY=VALUE",
                    help='controller overrides, as for run (e.g. --option \'controller={"swing_path": true}\')')
    st.add_argument("--set", dest="set", type=_assignment, action="append", default=[], metavar="DOTTED.KEY=VALUE",
                    help="a controller setting by its dotted path, as for run (controller.swing.kp=6 or swing.kp=6)")
    st.set_defaults(func=_cmd_settings)

    sw = sub.add_parser("sweep", help="a robustness grid of disturbed runs (local processes or Dask)")
    sw.add_argument("spec", type=Path, help="sweep spec (.toml or .json)")
    sw.add_argument("--out", type=Path, default=None, help="output folder (default: logs/sweep_<spec name>)")
    sw.add_argument("--workers", type=_positive_int, default=None, metavar="N",
                    help="local worker processes (default: the spec's, else the CPU count)")
    sw.add_argument("--dask", default=None, metavar="ADDRESS|local",
                    help="run on a Dask scheduler at ADDRESS, or on a LocalCluster ('local')")
    sw.add_argument("--report", type=Path, default=None, metavar="PATH.md", help="also write the report here")
    sw.add_argument("--refresh", action="store_true",
                    help="also re-run the finished runs this code did not make (their rows' commit differs)")
    sw.add_argument("--progress", dest="progress", action="store_true", default=None, help="always show a bar")
    sw.add_argument("--no-progress", dest="progress", action="store_false")
    sw.set_defaults(func=_cmd_sweep)
    return p


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return v


# -------------------------------------------------------------------------------------------- helpers
def _say(*lines: str) -> None:
    for line in lines:
        print(line, flush=True)


def _check_robot(name: str) -> None:
    """A known robot name, or a folder / description file that ``robots.load`` reads (else one-line error)."""
    try:
        from wbc_modes.robot import description as robots
    except ImportError:
        known: tuple[str, ...] = _KNOWN_ROBOTS
        robots = None  # type: ignore[assignment]
    else:
        try:
            known = tuple(robots.available())
        except Exception:  # noqa: BLE001
            known = _KNOWN_ROBOTS
    if name in known:
        return
    if robots is not None and (os.sep in name or "/" in name or name.endswith(".json") or Path(name).exists()):
        robots.load(name)  # RobotDescriptionError names what is wrong with the path
        return
    raise ParameterError(f"unknown robot {name!r}; expected one of {sorted(known)} or a path to a folder holding "
                         "description.json")


def _check_outdir(outdir: Path) -> Path:
    from sim.recording import check_writable

    check_writable(outdir / ".wbc_modes_write_test")
    return outdir


def _fmt(v: Any) -> str:
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)) and len(v) <= 6 and all(isinstance(x, (int, float)) for x in v):
        return "[" + ", ".join(f"{x:.4g}" if isinstance(x, float) else str(x) for x in v) + "]"
    s = str(v)
    return s if len(s) <= 70 else s[:67] + "..."


def _print_summary(summary: dict[str, Any], extra: dict[str, Any] | None = None) -> None:
    """A short two-column table: the runner's keys first, then the scenario's scalar results."""
    first = [
        "scenario",
        "sim_time_s",
        "ticks",
        "wall_time_s",
        "real_time_factor",
        "fell",
        "fall_reason",
        "interrupted",
        "error",
        "recording",
    ]
    rows = [(k, summary[k]) for k in first if k in summary and summary[k] is not None]
    skip = set(first) | {"config", "setup_time_s", "error_type"}
    for k, v in summary.items():
        if k in skip or isinstance(v, dict):
            continue
        if isinstance(v, (list, tuple)) and len(v) > 6:
            continue
        rows.append((k, v))
    for k, v in (extra or {}).items():
        rows.append((k, v))
    width = max(len(k) for k, _ in rows) if rows else 10
    _say("-" * (width + 30))
    for k, v in rows[:40]:
        _say(f"{k:<{width}}  {_fmt(v)}")
    _say("-" * (width + 30))


def _print_segments(segments: Any) -> None:
    """The commands scenario's segments, one line each: command, commanded and achieved speed, settle time."""
    if not segments:
        return
    def num(v: Any, f: str) -> str:
        return "-" if v is None else format(v, f)

    _say(f"{'t [s]':>6} {'command':<34} {'cmd':>5} {'got':>6} {'settle':>6} {'|phi|':>5}  states")
    for g in segments:
        cmd = ", ".join(f"{k}={v}" for k, v in g["command"].items())
        _say(f"{g['t_start']:6.2f} {cmd:<34.34} {num(g['commanded_speed'], '5.2f')} "
             f"{num(g['achieved_speed'], '6.3f')} {num(g['settle_time_s'], '6.2f')} "
             f"{num(g['max_abs_pitch_deg'], '5.2f')}  {' > '.join(g['states'])}")


def _one_line(exc: BaseException) -> str:
    msg = str(exc).strip() or type(exc).__name__
    if isinstance(exc, OSError) and exc.filename and str(exc.filename) not in msg:
        msg = f"{msg}: {exc.filename!s}"
    return " ".join(msg.split())


# ------------------------------------------------------------------------------------------- commands
def _cmd_run(args: argparse.Namespace) -> int:
    from sim.recording import check_writable
    from sim.runner import Runner
    from sim.scenarios import ScenarioConfig
    from wbc_modes.overrides import merge, nest

    name = args.scenario
    given = {"energy": args.energy, "speed": args.speed, "duration": args.duration, "robot": args.robot}
    options = merge(nest(dict(args.option)), nest(dict(args.set)))
    if args.timeline is not None:
        if name != "commands":
            raise ParameterError(f"--timeline is for scenario 'commands' only, not {name!r}")
        options["timeline"] = str(args.timeline)
    if name == "commands" and args.duration is None and options.get("timeline") is not None:
        from sim.scenarios.commands import Timeline

        given["duration"] = Timeline.from_option(options["timeline"], args.direction).default_duration
    cfg = ScenarioConfig(scenario=name, direction=args.direction, seed=args.seed, options=options,
                         **{k: v for k, v in given.items() if v is not None})
    _check_robot(cfg.robot)
    record = None if args.no_record else (args.record or args.outdir / f"{name}.rrd")
    json_path = args.json or args.outdir / f"{name}.json"
    from sim.figures import scenario_figures

    figures = scenario_figures(name)  # a scenario with its own figures (commands)
    if args.plots or figures is not None:
        _check_outdir(args.outdir)
    if args.dump_log is not None:
        check_writable(args.dump_log)
    # Validation, speed -> energy and path checks all happen here, before anything runs.
    runner = Runner(
        cfg,
        record=record,
        json_path=json_path,
        progress=args.progress,
        keep_log=bool(args.plots or args.dump_log),
    )
    if runner.config.energy is not None and args.speed is not None:
        _say(f"speed {args.speed:g} m/s -> energy {runner.config.energy:.4g} J (planner inverse map)")
    try:
        result = runner.run()
    finally:
        if runner.summary:
            _print_summary(runner.summary, {"summary": str(json_path)})
            _print_segments(runner.summary.get("segments"))
    if args.dump_log is not None and result.log is not None:
        _say(f"log: {result.log.dump(args.dump_log)}")
    if args.plots and result.log is not None:
        for p in result.log.plot(args.outdir, name):
            _say(f"plot: {p}")
    if figures is not None and runner.scenario is not None:
        for p in figures(runner.scenario, args.outdir):
            _say(f"figure: {p}")
    return EXIT_OK


def _cmd_sweep(args: argparse.Namespace) -> int:
    from sim.sweep import load_spec, run_sweep

    spec = load_spec(args.spec)
    out = args.out or DEFAULT_OUTDIR / f"sweep_{args.spec.stem}"
    _check_outdir(out)
    result = run_sweep(spec, out, workers=args.workers, dask=args.dask, progress=args.progress,
                       report=args.report, refresh=args.refresh)
    rows = result["rows"]
    ok = sum(bool(r.get("success")) for r in rows)
    err = sum(r.get("status") == "error" for r in rows)
    _say(f"sweep: {len(rows)} runs ({result['ran']} run now), {ok} without a fall, {err} errors",
         f"results: {result['json']}", f"table: {result['markdown']}",
         *(f"figure: {p}" for p in result["figures"]),
         *([f"report: {result['report']}"] if result.get("report") else []))
    return EXIT_OK


def _cmd_design(args: argparse.Namespace) -> int:
    from sim.recording import check_writable
    from wbc_modes.errors import DesignInfeasibleError

    _check_robot(args.robot)
    v_min, v_max = args.speeds
    if not 0.0 < v_min < v_max:
        raise ParameterError(f"--speeds must satisfy 0 < VMIN < VMAX [m/s], got {v_min:g} {v_max:g}")
    if args.mu <= 0.0:
        raise ParameterError(f"--mu must be > 0, got {args.mu:g}")
    if args.check and not args.check_duration > 2.0:
        raise ParameterError(f"--check-duration must be > 2 s (the runs' metrics start at 2 s), got "
                             f"{args.check_duration:g}")
    for path in (args.json, args.plot):
        if path is not None:
            check_writable(path)
    from sim.runner import write_json
    from wbc_modes.design import design_springs
    from wbc_modes.design.types import DesignSettings

    _say(f"designing springs for {args.robot} at {v_min:g}-{v_max:g} m/s, mu = {args.mu:g} (tens of seconds)")
    try:
        res = design_springs(args.robot, (v_min, v_max), args.mu,
                             settings=DesignSettings(grid=args.grid, max_evaluations=args.max_evaluations,
                                                     n_final=args.n_final))
    except DesignInfeasibleError as exc:
        if args.json is not None and exc.evaluation is not None:
            write_json(args.json, {"error": str(exc), "constraint": exc.constraint,
                                   "evaluation": exc.evaluation.as_dict()})  # type: ignore[attr-defined]
        raise
    ref = res.reference
    _say(f"design: k_alpha = {res.k_alpha:.4g} N m/rad, k_r = {res.k_r:.4g} N/m, r0 = {res.r0:.4g} m, score "
         f"{res.score:.3f} (binding: {res.evaluation.binding.name}; {res.n_evaluations} search evaluations)")
    if ref is not None:
        _say(f"reference (the description's springs): k_alpha = {ref.k_alpha:.4g}, k_r = {ref.k_r:.4g}, "
             f"r0 = {ref.r0:.4g}, score {ref.score:.3f} (binding: {ref.binding.name})")
    refm = {} if ref is None else {c.name: c for c in ref.constraints}
    _say("normalised margins (>= 0: satisfied; the score is the smallest), raw margin in the constraint's units:",
         f"{'constraint':<18} {'value':>10} {'limit':>10} {'margin':>10} {'units':<6} {'norm.':>7} {'ref':>7}")
    for c in res.evaluation.constraints:
        r = refm.get(c.name)
        _say(f"{c.name:<18} {c.value:10.4g} {c.limit:10.4g} {c.margin:10.4g} {c.units:<6} {c.normalized:7.3f} "
             f"{(f'{r.normalized:7.3f}' if r is not None else '      -')}")
    if res.evaluation.operating_energies is not None:
        e_a, e_b = res.evaluation.operating_energies
        _say(f"operating energies: {e_a:.4g} - {e_b:.4g} J (speed map E -> v in the JSON)")
    if args.json is not None:
        _say(f"result: {write_json(args.json, res.as_dict())}")
    if args.plot is not None:
        from sim.figures.design import plot_design

        _say(f"figure: {plot_design(res, args.plot)}")
    if args.check:
        from sim.design_check import check_design

        speeds = (v_min, 0.5 * (v_min + v_max), v_max)
        _say(f"check: this design's trot and pronk on the full robot at {', '.join(f'{v:g}' for v in speeds)} m/s, "
             f"{args.check_duration:g} s each (mean speed over the plan's after 2 s):")
        chk = check_design(args.robot, {"k_alpha": res.k_alpha, "k_r": res.k_r, "r0": res.r0}, speeds,
                           args.check_duration, say=_say, energy_top=_speed_map_top(res.evaluation.speed_map))
        rule = "true" if chk.takeoff_feasibility else "false"
        er = chk.gait.get("energy_range")
        er_text = "" if er is None else f", energy_range = [{er[0]:.6g}, {er[1]:.6g}]"
        _say(f"worst |v / v_plan - 1| of the trot: {chk.worst[False]:.3f} with the preset's take-off rules, "
             f"{chk.worst[True]:.3f} with the feasibility take-off; of the pronk: {chk.worst_pronk:.3f}")
        _say(f"proposed gait block (the description's \"gait\", a generated variant's [gait] table; the JSON's "
             f"check.gait): takeoff_feasibility = {rule}{er_text}")
        if args.json is not None:
            _say(f"result: {write_json(args.json, {**res.as_dict(), 'check': chk.as_dict()})}")
    return EXIT_OK


def _speed_map_top(speed_map: Any) -> float | None:
    """The top energy of a design's speed map [J] (``None`` without a map): its check plans on the design's
    manifold range up to it (:func:`sim.design_check.design_description`)."""
    if speed_map is None or not len(speed_map.energies):
        return None
    return float(speed_map.energies[-1])


#: The main job: the paper's fast trot on the full robot (§VI-C).
DEMO = {"scenario": "trot", "energy": 14.0, "duration": 20.0}


def _cmd_demo(args: argparse.Namespace) -> int:
    from sim.runner import Runner
    from sim.scenarios import ScenarioConfig

    name = str(DEMO["scenario"])
    _check_outdir(args.outdir)
    duration = float(DEMO["duration"]) if args.duration is None else args.duration
    cfg = ScenarioConfig(scenario=name, energy=float(DEMO["energy"]), duration=duration)
    _say(f"demo: {name} at {cfg.energy:g} J for {cfg.duration:g} s")
    runner = Runner(
        cfg,
        record=args.outdir / f"{name}.rrd",
        json_path=args.outdir / f"{name}.json",
        progress=args.progress,
        keep_log=False,
    )
    try:
        runner.run()
    finally:
        if runner.summary:
            _print_summary(runner.summary, {"summary": str(args.outdir / f"{name}.json")})
    code = EXIT_OK
    if not args.no_figures:
        code = _figures(args.outdir, None)
    _say(f"open the recording with: rerun {args.outdir / (name + '.rrd')}")
    return code


def _figures(outdir: Path, only: str | None) -> int:
    import sim.figures as figs

    modules = None
    if only:
        wanted = [w.strip() for w in only.split(",") if w.strip()]
        known = {m.rsplit(".", 1)[-1]: m for m in figs.FIGURE_MODULES}
        bad = [w for w in wanted if w not in known]
        if bad:
            raise ParameterError(f"unknown figure group(s) {bad}; expected a subset of {sorted(known)}")
        modules = tuple(known[w] for w in wanted)
    _check_outdir(outdir)
    report = figs.make_all(outdir, modules=modules)
    for p in report.written:
        _say(f"figure: {p}")
    for mod, why in report.problems.items():
        print(f"{PROG}: figures: {mod}: {why}", file=sys.stderr, flush=True)
    return EXIT_OK if report.ok else EXIT_FAILED


def _cmd_figures(args: argparse.Namespace) -> int:
    return _figures(args.outdir, args.only)


def _cmd_modes(args: argparse.Namespace) -> int:
    from sim.runner import ENERGY_RANGE

    try:
        from wbc_modes.modes import MODES, compute_eigenmanifold
    except ImportError as exc:
        raise ParameterError(f"the modal analysis (wbc_modes.modes) is not available: {exc}") from None
    from wbc_modes.params import SagittalParams
    from wbc_modes.reduced.model import ReducedModel

    modes = tuple(MODES) if args.mode == "all" else (args.mode,)
    for mode in modes:
        if mode not in MODES:
            raise ParameterError(f"unknown mode {mode!r}; expected one of {list(MODES)} or 'all'")
    rng = tuple(args.energy_range) if args.energy_range else ENERGY_RANGE
    if not rng[0] < rng[1]:
        raise ParameterError(f"energy range must be increasing, got {rng[0]:g} .. {rng[1]:g} J")
    if not args.no_plots:
        _check_outdir(args.outdir)
    model = ReducedModel(SagittalParams.paper())
    try:
        from wbc_modes.modes import default_cache_dir

        _say(f"cache: {default_cache_dir()}")
    except ImportError:  # pragma: no cover
        pass
    for mode in modes:
        man = compute_eigenmanifold(model, mode=mode, energy_range=rng, cache=not args.no_cache)
        rep = man.report() if hasattr(man, "report") else {}
        _say(
            f"eigenmanifold {mode!r}: {len(man.orbits)} orbits, E in [{man.energy_range[0]:.4g}, "
            f"{man.energy_range[1]:.4g}] J"
        )
        for k, v in rep.items():
            if not isinstance(v, dict):
                _say(f"  {k}: {_fmt(v)}")
    if not args.no_plots:
        return _figures(args.outdir, "modes")
    return EXIT_OK


def _cmd_settings(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from wbc_modes.control.presets import preset
    from wbc_modes.control.settings import bind_schedule, with_overrides
    from wbc_modes.control.settings_table import format_rows, settings_rows
    from wbc_modes.gaits import gait_defaults, library_for
    from wbc_modes.robot.description import load
    from wbc_modes.robot.model import RobotModel

    robot = RobotModel(load(args.robot))
    s = preset(args.gait, args.variant, robot)
    for key, value in args.option:
        if key != "controller" or not isinstance(value, dict):
            raise ParameterError(f"settings takes --option controller={{...}} only, got {key}={value!r}")
        s = with_overrides(s, value)
    sets = {k.removeprefix("controller."): v for k, v in args.set}
    if sets:
        s = with_overrides(s, sets)
    s = replace(s, swing_schedule=bind_schedule(s.swing_schedule, robot, library_for(robot, s.qp.mu)))  # its plans
    energy = args.energy if args.energy is not None else float(gait_defaults(robot).default_energy)
    _say(f"{args.gait} preset {args.variant!r} for {robot.desc.name}, swing settings at E^d = {energy:g} J:",
         format_rows(settings_rows(s, energy)))
    return EXIT_OK


def _cmd_plan(args: argparse.Namespace) -> int:
    import numpy as np

    from sim.runner import ENERGY_RANGE, build_planner

    if args.num < 1:
        raise ParameterError(f"--num must be >= 1, got {args.num}")
    if args.mu <= 0:
        raise ParameterError(f"--mu must be > 0, got {args.mu:g}")
    from wbc_modes.errors import PlanningError

    lo, hi = ENERGY_RANGE
    energies = list(args.energies or [])
    for e in energies:
        if not lo <= e <= hi:
            from wbc_modes.errors import EnergyOutOfRangeError

            raise EnergyOutOfRangeError(
                f"energy {e:g} J is outside the planner's range: expected {lo:g} <= E <= {hi:g} J"
            )
    if args.json is not None:
        from sim.recording import check_writable

        check_writable(args.json)
    planner = build_planner(mu=args.mu)
    if not energies:  # spread over the energies where a gait (with a flight phase) exists
        g_lo, g_hi = getattr(planner, "gait_energy_range", ENERGY_RANGE)
        energies = [float(e) for e in np.linspace(g_lo, g_hi, args.num)]
    head = (
        f"{'E [J]':>7} {'x_TD':>8} {'z_TD':>7} {'xd_TD':>7} {'zd_TD':>7} {'a_h':>7} {'r_h':>6} "
        f"{'a_f':>7} {'r_f':>6} {'t_st':>6} {'t_fl':>6} {'v [m/s]':>8}"
    )
    _say(
        f"gait table (mu = {args.mu:g}, direction {args.direction:+d}); x, z [m], xd, zd [m/s], "
        "angles [rad], lengths [m], times [s]",
        head,
    )
    rows: list[dict[str, Any]] = []
    for e in energies:
        try:
            plan = planner.touchdown(float(e), direction=args.direction)
        except PlanningError as exc:  # one energy without a gait: say why, go on with the others
            rows.append({"E": float(e), "error": _one_line(exc)})
            _say(f"{float(e):7.3f}  no gait: {_one_line(exc)}")
            continue
        x_b = np.asarray(plan.x_b, dtype=float)
        xd = np.asarray(plan.xdot_b, dtype=float)
        p = np.asarray(plan.p_atk, dtype=float)
        row = dict(
            E=float(e),
            x_td=float(x_b[0]),
            z_td=float(x_b[1]),
            xdot_td=float(xd[0]),
            zdot_td=float(xd[1]),
            alpha_h=float(p[0]),
            r_h=float(p[1]),
            alpha_f=float(p[2]),
            r_f=float(p[3]),
            t_stance=float(plan.t_stance),
            t_flight=float(plan.t_flight),
            speed=float(plan.speed),
        )
        rows.append(row)
        _say(
            f"{row['E']:7.3f} {row['x_td']:8.4f} {row['z_td']:7.4f} {row['xdot_td']:7.3f} "
            f"{row['zdot_td']:7.3f} {row['alpha_h']:7.4f} {row['r_h']:6.4f} {row['alpha_f']:7.4f} "
            f"{row['r_f']:6.4f} {row['t_stance']:6.3f} {row['t_flight']:6.3f} {row['speed']:8.3f}"
        )
    if args.json is not None:
        from sim.runner import write_json

        write_json(args.json, {"mu": args.mu, "direction": args.direction, "rows": rows})
        _say(f"table: {args.json}")
    return EXIT_OK if any("error" not in r for r in rows) else EXIT_FAILED


def _versions() -> str:
    from importlib import metadata

    parts = []
    for pkg in ("wbc_modes", "rerun-sdk", "numpy", "pybullet", "pin", "proxsuite"):
        try:
            parts.append(f"{pkg} {metadata.version(pkg)}")
        except metadata.PackageNotFoundError:
            parts.append(f"{pkg} (not installed)")
    return ", ".join(parts)


# ----------------------------------------------------------------------------------------------- main
def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``wbc-modes``.

    Args:
        argv: Arguments without the program name (default: ``sys.argv[1:]``).

    Returns:
        The exit code: 0 ok, 1 partly failed, 2 bad input or error (one line on stderr), 130 interrupted.
    """
    parser = build_parser()
    try:
        args = parser.parse_args(list(argv) if argv is not None else None)
    except _UsageError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr, flush=True)
        return EXIT_USAGE
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    if args.version:
        _say(_versions())
        return EXIT_OK
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        print(
            f"{PROG}: interrupted; the recording and summary hold everything up to here",
            file=sys.stderr,
            flush=True,
        )
        return EXIT_INTERRUPTED
    except (WbcModesError, OSError) as exc:
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr, flush=True)
        return EXIT_USAGE
    except Exception as exc:
        if os.environ.get("WBC_MODES_DEBUG"):
            raise
        print(
            f"{PROG}: internal error: {type(exc).__name__}: {_one_line(exc)} "
            "(set WBC_MODES_DEBUG=1 for the traceback)",
            file=sys.stderr,
            flush=True,
        )
        return EXIT_FAILED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
