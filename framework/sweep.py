"""Parameter sweeps: a grid of experiments, run in worker processes or on a Dask cluster.

A sweep is a base :class:`rbfnn.experiment.ExperimentConfig` and a grid of values. Each grid
point is one run, identified by a hash of its full configuration. Its metrics are written to
``OUT/runs/<id>.json`` (atomically) as soon as it finishes, so a sweep that is killed part-way
and started again skips the runs it already has and ends with the same summary as an
uninterrupted one. Locally the runs go to worker processes; with a scheduler address they go to
a Dask cluster (``dask.distributed``), which also retries a run whose worker died. With
``batch`` > 1, each task is a lockstep batch of runs that share :data:`BATCH_KEYS`
(:func:`run_points`), written and retried together when the batch finishes.

The sweep file is TOML::

    [experiment]              # rbfnn.experiment.ExperimentConfig settings
    robot = "paper_2dof"
    controller = "rbfnn-o"
    duration = 60.0
    rate = 100.0
    [experiment.params]       # fixed controller parameters
    K1 = [10.0, 6.0]
    K2 = [3.0, 1.8]
    [grid]                    # lists of values; the sweep runs their Cartesian product
    m = [10, 20, 40]          # controller parameters ...
    sigma = [0.8, 1.1, 1.4]
    seed = [0, 1]             # ... or experiment settings
    [output]                  # optional
    heatmap = ["m", "sigma"]  # the heatmap's axes (default: the first two grid keys)
"""

from __future__ import annotations

import csv
import functools
import hashlib
import io
import itertools
import json
import os
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from .errors import ParameterError, RbfnnError
from .io import write_json, write_text
from .validation import check_int

__all__ = [
    "SweepSpec",
    "load_spec",
    "run_sweep",
    "summary_rows",
    "run_point",
    "run_points",
    "batches",
    "point_id",
    "BATCH_KEYS",
]


@dataclass
class SweepSpec:
    """A sweep: the base experiment, the grid, and output options.

    Attributes
    ----------
    base : dict
        :class:`~rbfnn.experiment.ExperimentConfig` settings shared by every run.
    grid : dict of str to list
        Values per key; keys are experiment settings or controller parameters.
    heatmap : tuple of str
        The two grid keys on the heatmap's axes.
    source : str
        Where the spec came from, for messages.
    """

    base: dict[str, Any]
    grid: dict[str, list[Any]]
    heatmap: tuple[str, ...] = ()
    source: str = "<spec>"
    #: What :meth:`check` last passed (base and grid as JSON), so that it loads the robots
    #: and warns once however often it is called on an unchanged spec.
    _checked: str | None = field(default=None, repr=False, compare=False)
    #: (nq, nv) of each robot :meth:`check` loaded, by robot and locks (as JSON).
    _arms: dict[str, tuple[int, int]] = field(default_factory=dict, repr=False, compare=False)

    def points(self) -> Iterator[dict[str, Any]]:
        """The grid points, in grid order (the last key varies fastest)."""
        keys = list(self.grid)
        for values in itertools.product(*(self.grid[k] for k in keys)):
            yield dict(zip(keys, values, strict=True))

    def check(self, robots_here: bool = True) -> None:
        """Check what every grid point shares, before any run.

        ``robots_here=False`` (the runs go to a Dask cluster): a URDF path that does not exist
        on this machine is left for the workers to load, with a warning.

        The robots load (each value of ``robot`` with each of ``lock_joints``), every value
        of a grid key that is an experiment setting is valid on the base, and every other key,
        in ``[grid]`` or ``[experiment.params]``, is a parameter of each controller of the
        sweep whose values it accepts. What only a run can tell (a controller's setup on the
        arm, a diverged run) is left to the runs, which record it.

        Raises
        ------
        rbfnn.errors.ParameterError
            Naming the sweep file, the key and the valid choices.
        """
        key = json.dumps([self.base, self.grid, robots_here], sort_keys=True, default=repr)
        if key != self._checked:
            self._check_now(robots_here)
            self._checked = key

    def _check_now(self, robots_here: bool) -> None:
        from .controllers import make_controller, parameter_names
        from .experiment import ExperimentConfig, build_robot

        src, settings = self.source, _settings()
        try:
            base = ExperimentConfig.from_dict(self.base)
        except RbfnnError as exc:
            raise ParameterError(f"{src}: [experiment]: {exc}") from None
        for k, values in self.grid.items():
            for v in values if k in settings else ():
                try:
                    ExperimentConfig.from_dict({**self.base, k: v})
                except RbfnnError as exc:
                    raise ParameterError(f"{src}: [grid] {k} = {v!r}: {exc}") from None
        for robot, locks in itertools.product(
            self.grid.get("robot", [base.robot]), self.grid.get("lock_joints", [base.lock_joints])
        ):
            if not robots_here and _is_path(robot) and not Path(robot).exists():
                warnings.warn(
                    f"{src}: robot {robot!r} is not a file on this machine; it is not checked "
                    "here, and each run loads it on its worker.",
                    stacklevel=2,
                )
                continue
            try:
                arm = build_robot(base.replace(robot=robot, lock_joints=locks))
            except RbfnnError as exc:
                raise ParameterError(f"{src}: robot {robot!r}: {exc}") from None
            self._arms[json.dumps([robot, locks])] = (arm.nq, arm.nv)
        fixed = dict(base.params)
        keys = [k for k in self.grid if k not in settings]
        for name in self.grid.get("controller", [base.controller]):
            valid = parameter_names(name)
            if valid is not None:
                accepted = parameter_names(name, deprecated=True) or valid  # old names warn
                for where, names in (("[experiment.params]", list(fixed)), ("[grid]", keys)):
                    unknown = [k for k in names if k not in accepted]
                    if unknown:
                        what, also = "is not a parameter", ""
                        if where == "[grid]":
                            what = "is neither an experiment setting nor a parameter"
                            also = f"; experiment settings: {', '.join(sorted(settings))}"
                        raise ParameterError(
                            f"{src}: {where} key {unknown[0]!r} {what} of controller {name!r}; "
                            f"its parameters: {', '.join(valid)}{also}."
                        )
            try:
                make_controller(name, **fixed)
            except RbfnnError as exc:
                raise ParameterError(f"{src}: [experiment.params]: {exc}") from None
            for k in keys:
                for v in self.grid[k]:
                    try:
                        make_controller(name, **{**fixed, k: v})
                    except RbfnnError as exc:
                        raise ParameterError(f"{src}: [grid] {k} = {v!r}: {exc}") from None

    def check_memory(self, concurrent: int, batched: bool = False) -> None:
        """Refuse a sweep whose ``concurrent`` runs at a time (in lockstep batches when
        ``batched``) would not fit in memory.

        Uses the arms :meth:`check` loaded (an arm only the workers have is left to them).

        Raises
        ------
        rbfnn.errors.ParameterError
            The largest point's records, times ``concurrent``, exceed the available memory.
        """
        from .engine.checks import check_memory
        from .experiment import ExperimentConfig

        worst = None
        for point in self.points():
            c = ExperimentConfig.from_dict(self.config(point))
            dims = self._arms.get(json.dumps([c.robot, c.lock_joints]))
            if dims is None:
                continue
            ticks = int(round(c.duration / c.control_dt))
            size = ticks * (2 * dims[0] + 6 * dims[1])
            if worst is None or size > worst[0]:
                worst = (size, ticks, c.control_dt, *dims)
        if worst is not None:
            _, ticks, dt, nq, nv = worst
            where = "duration in [experiment] or [grid]"
            owner = f"{self.source}, {concurrent} at a time"
            check_memory(owner, ticks, dt, nq, nv, concurrent, where=where, batched=batched)

    def config(self, point: dict[str, Any]) -> dict[str, Any]:
        """The full :class:`ExperimentConfig` dict of one grid point.

        A grid key that names an experiment setting sets it; any other key is a controller
        parameter.
        """
        settings = _settings()
        cfg = json.loads(json.dumps(self.base))
        cfg.setdefault("params", {})
        for k, v in point.items():
            if k in settings:
                cfg[k] = v
            else:
                cfg["params"][k] = v
        return cfg


@functools.cache
def _settings() -> frozenset[str]:
    """The experiment settings a grid key can name: ExperimentConfig's fields but ``params``."""
    from .experiment import ExperimentConfig

    return frozenset(f.name for f in fields(ExperimentConfig)) - {"params"}


def _is_path(robot: object) -> bool:
    """Whether a ``robot`` setting names a URDF file rather than a registry name or chain."""
    text = str(robot)
    return text.lower().endswith(".urdf") or "/" in text or os.sep in text


def load_spec(path: str | os.PathLike, robots_here: bool = True) -> SweepSpec:
    """Read and check a sweep TOML file (``robots_here``: see :meth:`SweepSpec.check`).

    Raises
    ------
    rbfnn.errors.ParameterError
        Missing file, bad TOML, no grid, a grid value that is not a non-empty list, an
        experiment setting or controller parameter that does not exist, a bad value of one, or
        a robot that does not load (:meth:`SweepSpec.check`); the message names the file and
        the key.
    """
    import tomllib

    p = Path(path)
    if not p.is_file():
        raise ParameterError(f"{p}: no such sweep file; expected a TOML file with a [grid].")
    try:
        doc = tomllib.loads(p.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{p}: not valid TOML ({exc}).") from None
    return spec_from_dict(doc, source=str(p), robots_here=robots_here)


def spec_from_dict(
    doc: dict[str, Any], source: str = "<spec>", robots_here: bool = True
) -> SweepSpec:
    """A :class:`SweepSpec` from the parsed TOML document (see :func:`load_spec`), checked with
    :meth:`SweepSpec.check`."""
    unknown = sorted(set(doc) - {"experiment", "grid", "output"})
    if unknown:
        raise ParameterError(
            f"{source}: unknown table(s) {unknown}; expected [experiment], [grid], [output]."
        )
    base = dict(doc.get("experiment", {}))
    grid = doc.get("grid")
    if not isinstance(grid, dict) or not grid:
        raise ParameterError(f"{source}: needs a non-empty [grid] table of value lists.")
    for k, v in grid.items():
        if not isinstance(v, list) or not v:
            raise ParameterError(
                f"{source}: grid key '{k}' must be a non-empty list of values. Got {v!r} instead."
            )
    if "params" in grid:
        raise ParameterError(f"{source}: 'params' cannot be a grid key; name the parameters.")
    out = doc.get("output", {})
    heatmap = tuple(out.get("heatmap", list(grid)[:2]))
    missing = [k for k in heatmap if k not in grid]
    if missing or len(heatmap) not in (1, 2):
        raise ParameterError(
            f"{source}: [output] heatmap must name one or two grid keys. Got {list(heatmap)}."
        )
    spec = SweepSpec(base=base, grid=grid, heatmap=heatmap, source=source)
    spec.check(robots_here)  # what every point shares (names, values, the robot), before any run
    return spec


def point_id(config: dict[str, Any]) -> str:
    """A stable identifier of a run: the hash of its canonical JSON configuration."""
    text = json.dumps(config, sort_keys=True, separators=(",", ":"))
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def run_point(config: dict[str, Any]) -> dict[str, Any]:
    """Run one configuration and return its record (the worker's task).

    A documented failure (bad parameters, a diverged run) is recorded with its message, not
    raised, so one bad grid point does not stop a sweep.
    """
    from .experiment import ExperimentConfig, build

    t0 = time.perf_counter()
    record: dict[str, Any] = {"id": point_id(config), "config": config}
    try:
        exp = build(ExperimentConfig.from_dict(config))
        res = exp.run(on_divergence="return")
        record["status"] = res.status
        record["message"] = res.message
        record["metrics"] = point_metrics(exp, res)
        record.update(guard_record(res))
    except RbfnnError as exc:
        record["status"] = "error"
        record["message"] = str(exc)
        record["metrics"] = None
    record["wall_s"] = time.perf_counter() - t0
    return record


#: Settings the runs of one lockstep batch must share (the rest may differ run by run): those
#: that make the robot, the loop's timing, and the plant's engine.
BATCH_KEYS = (
    "robot",
    "lock_joints",
    "inertia",
    "model_armature",
    "profile",  # a profile may put rotor inertia in the robot (hobby)
    "duration",
    "rate",
    "substeps",
    "integrator",
    "plant",
)

#: Settings that make the reference: runs of a batch that agree on them share one.
_TRAJECTORY_KEYS = (  # within a batch, which shares BATCH_KEYS (the robot among them)
    "trajectory",
    "period",
    "harmonics",
    "seed",
    "margin",
    "amplitude",
    "frame",
    "center",
    "radius",
    "cycle",
    "smoothing",
    "points",
    "speed",
    "orientation",
    "start",
)


def _key(config: dict[str, Any], keys: tuple[str, ...]) -> str:
    return json.dumps([config.get(k) for k in keys])


def run_points(configs: list[dict[str, Any]], threads: int = 1) -> list[dict[str, Any]]:
    """Run configurations that share :data:`BATCH_KEYS` in one lockstep batch (a worker's task).

    The runs go through :func:`rbfnn.batch.simulate_batch` on one robot, each with its own
    reference, plant and controller, and give the records :func:`run_point` would, to rounding
    (a batch equals its sequential runs to 1e-12). A run whose configuration or controller setup
    fails is recorded with its message and the others go on; if the batch itself fails, each
    run is run alone.

    Parameters
    ----------
    configs : list of dict
        Experiment configurations (:meth:`~rbfnn.experiment.ExperimentConfig.to_dict`).
    threads : int
        Threads of ``abaInParallel``.

    Returns
    -------
    list of dict
        One record per configuration, in order; ``wall_s`` is the whole batch's.
    """
    from .batch import simulate_batch
    from .engine.profiles import loop_lag
    from .experiment import Experiment, ExperimentConfig, build, build_robot, build_trajectory

    if len({_key(c, BATCH_KEYS) for c in configs}) > 1:
        raise ParameterError(f"run_points needs configurations that share {BATCH_KEYS}.")
    t0 = time.perf_counter()
    records: list[dict[str, Any]] = [
        {"id": point_id(c), "config": c, "status": "error", "metrics": None} for c in configs
    ]
    robot = None
    trajectories: dict[str, Any] = {}
    runs: list[tuple[int, Experiment]] = []
    for i, config in enumerate(configs):
        try:
            cfg = ExperimentConfig.from_dict(config)
            if robot is None:
                robot = build_robot(cfg)
            key = _key(config, _TRAJECTORY_KEYS)
            if key not in trajectories:
                trajectories[key] = build_trajectory(cfg, robot)
            exp = build(cfg, robot=robot, trajectory=trajectories[key], checked=True)
            # exp.robot: the arm with an identified model's values, where the run has one.
            exp.controller.setup(
                exp.robot,
                exp.trajectory,
                cfg.control_dt,
                lag=loop_lag(exp.sensing, exp.actuation),
            )
            runs.append((i, exp))
        except RbfnnError as exc:  # as run_point records it
            records[i]["message"] = str(exc)
    try:
        results = (
            simulate_batch(
                robot,
                [e.controller for _, e in runs],
                [e.trajectory for _, e in runs],
                runs[0][1].config.duration,
                control_dt=runs[0][1].config.control_dt,
                substeps=runs[0][1].config.substeps,
                integrator=runs[0][1].config.integrator,
                plants=[e.plant for _, e in runs],
                sensing=[e.sensing for _, e in runs],
                actuation=[e.actuation for _, e in runs],
                threads=threads,
                setup=False,
                on_divergence="return",
            )
            if runs
            else []
        )
    except RbfnnError:  # e.g. shorter than one control period: each run reports its own
        return [run_point(c) for c in configs]
    for (i, exp), res in zip(runs, results, strict=True):
        records[i].update(
            status=res.status,
            message=res.message,
            metrics=point_metrics(exp, res),
            **guard_record(res),
        )
    wall = time.perf_counter() - t0
    for rec in records:
        rec["wall_s"] = wall
    return records


def batches(todo: list[tuple[str, dict[str, Any]]], size: int) -> list[list[tuple[str, dict]]]:
    """Split runs into lockstep batches of at most ``size`` runs that share
    :data:`BATCH_KEYS`, in order of first appearance."""
    groups: dict[str, list[tuple[str, dict]]] = {}
    for rid, cfg in todo:
        groups.setdefault(_key(cfg, BATCH_KEYS), []).append((rid, cfg))
    return [g[i : i + size] for g in groups.values() for i in range(0, len(g), size)]


def _load_done(runs: Path, ids: set[str]) -> dict[str, dict[str, Any]]:
    done = {}
    for rid in ids:
        p = runs / f"{rid}.json"
        if p.is_file():
            try:
                rec = json.loads(p.read_text())
            except (OSError, json.JSONDecodeError):
                continue  # never a torn file (writes are atomic), but a foreign one is redone
            if rec.get("id") == rid:
                done[rid] = rec
    return done


def run_sweep(
    spec: SweepSpec,
    out: str | os.PathLike,
    *,
    jobs: int | None = None,
    scheduler: str | None = None,
    retries: int = 2,
    batch: int = 1,
    progress: bool = True,
    log: Callable[[str], Any] = print,
    heatmap: Callable[[SweepSpec, list[dict[str, Any]], Path], Any] | None = None,
) -> list[dict[str, Any]]:
    """Run every grid point not yet in ``out``, then write the summary (and the heatmap).

    Parameters
    ----------
    spec : SweepSpec
    out : path
        Output folder: ``runs/<id>.json``, ``summary.csv``, ``sweep.json`` and, with
        ``heatmap``, ``heatmap.png``.
    jobs : int, optional
        Local worker processes (default: the available cores). Ignored with ``scheduler``.
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a Dask scheduler; the runs go to its workers.
    retries : int
        Dask retries of a run whose task failed or whose worker died.
    batch : int
        Runs per task: grid points that share :data:`BATCH_KEYS` are stepped together in
        lockstep batches of up to this many (:func:`run_points`; locally, no more than it
        takes to give every worker a batch), written when their batch finishes and retried
        together. Their metrics equal one run per task's to rounding, so a resumed sweep whose
        batches regroup matches an uninterrupted one to rounding, not bit for bit. A batch
        holds all its runs' records in memory. 1: one run per task.
    progress : bool
        tqdm bar over runs.
    log : callable
        Where the sweep's one-line notes go.
    heatmap : callable, optional
        ``heatmap(spec, records, path)`` draws the heatmap (``rbfnn sweep`` passes
        :func:`rbfnn.plots.sweep_heatmap`); it raises ValueError when there is nothing to draw.

    Returns
    -------
    list of dict
        One record per grid point, in grid order. ``OUT/heatmap.png`` exists afterwards only
        if one was asked for and could be drawn (some run has a finite MATE).

    Raises
    ------
    rbfnn.errors.ParameterError
        What every point shares is wrong (:meth:`SweepSpec.check`); nothing has run.
    """
    from .parallel import default_jobs

    size = check_int(batch, "batch", "run_sweep")
    # Errors every point would share end the sweep here, not once per point.
    spec.check(robots_here=scheduler is None)
    workers = jobs or default_jobs()
    if not scheduler:  # a cluster's workers have their own memory
        spec.check_memory(min(workers, len(list(spec.points()))) * size, batched=size > 1)
    outp = Path(out)
    runs = outp / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    points = list(spec.points())
    configs = [spec.config(p) for p in points]
    ids = [point_id(c) for c in configs]
    done = _load_done(runs, set(ids))
    todo = [(rid, c) for rid, c in zip(ids, configs, strict=True) if rid not in done]
    write_json(
        outp / "sweep.json",
        {"source": spec.source, "base": spec.base, "grid": spec.grid, "runs": len(points)},
    )
    log(
        f"{len(points)} runs in the grid; {len(done)} already done in {runs}; {len(todo)} to run"
        + (f" on {scheduler}" if scheduler else "")
    )
    bar = None
    if progress and todo:
        from .progress import bar as count_bar

        bar = count_bar(len(todo), "sweep", unit="run")

    def finished(rec: dict[str, Any]) -> None:
        write_json(runs / f"{rec['id']}.json", rec)  # as soon as it finishes, atomically
        done[rec["id"]] = rec
        if bar is not None:
            bar.update(1)

    if not scheduler:  # as many tasks as workers at least, while there are runs for them
        size = min(size, max(1, -(-len(todo) // workers)))
    tasks = batches(todo, size)
    try:
        if todo and scheduler:
            _run_dask(tasks, scheduler, retries, finished)
        elif todo:
            _run_local(tasks, workers, finished)
    finally:
        if bar is not None:
            bar.close()
    records = [done[rid] for rid in ids]
    for rec, p in zip(records, points, strict=True):
        rec["point"] = p
    write_text(outp / "summary.csv", summary_csv(spec, records))
    # No file without one, not an earlier sweep's: OUT/heatmap.png exists iff it shows these runs.
    (outp / "heatmap.png").unlink(missing_ok=True)
    if heatmap is not None:
        try:
            heatmap(spec, records, outp / "heatmap.png")
        except ValueError as exc:  # nothing finite to draw
            (outp / "heatmap.png").unlink(missing_ok=True)
            log(f"no heatmap: {exc}")
    return records


def _task(configs: list[dict[str, Any]], threads: int = 1) -> list[dict[str, Any]]:
    """One task of a sweep: a single run, or a lockstep batch of runs; each record notes the
    task's size (``batch``)."""
    records = [run_point(configs[0])] if len(configs) == 1 else run_points(configs, threads)
    for rec in records:
        rec["batch"] = len(configs)
    return records


def _run_local(tasks, jobs: int, finished) -> None:
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from .parallel import _context, default_jobs

    if jobs <= 1:  # one process: a batch may use every core for its ABA calls
        for task in tasks:
            for rec in _task([cfg for _, cfg in task], default_jobs()):
                finished(rec)
        return
    with ProcessPoolExecutor(max_workers=jobs, mp_context=_context()) as ex:
        futures = [ex.submit(_task, [cfg for _, cfg in task]) for task in tasks]
        for f in as_completed(futures):
            for rec in f.result():
                finished(rec)


def _batch_id(task: list[tuple[str, dict[str, Any]]]) -> str:
    """A batch's identifier: the hash of its runs' ids (a Dask key no other batch has)."""
    return "batch-" + hashlib.sha1(",".join(rid for rid, _ in task).encode()).hexdigest()[:12]


def _run_dask(tasks, scheduler: str, retries: int, finished) -> None:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ParameterError(
            "--scheduler needs dask.distributed: pip install 'rbfnn[dask]'."
        ) from None
    try:
        client = Client(scheduler, timeout="10s")
    except OSError as exc:
        raise ParameterError(
            f"Cannot reach the Dask scheduler {scheduler!r} ({exc}); expected tcp://HOST:PORT "
            "of a running scheduler."
        ) from None
    with client:
        futures = [
            client.submit(
                _task,
                [cfg for _, cfg in task],
                key="rbfnn-" + (task[0][0] if len(task) == 1 else _batch_id(task)),
                retries=retries,
                pure=False,
            )
            for task in tasks
        ]
        for fut in as_completed(futures):
            for rec in fut.result():
                finished(rec)


def point_metrics(exp, res) -> dict[str, Any] | None:
    """A run's record metrics: MATE, MAAE and RMS per joint (:meth:`Experiment.metrics`), and
    on a tool path ``tool_error_mm`` (:meth:`Experiment.tool_error`); None without a tick."""
    if not len(res):
        return None
    m: dict[str, Any] = dict(exp.metrics(res))
    tool = exp.tool_error(res)
    if tool is not None:
        m["tool_error_mm"] = tool * 1e3
    return m


def guard_record(res: Any) -> dict[str, Any]:
    """``{"guard": [events]}`` of a learning controller's run (what its learning guard did,
    :mod:`rbfnn.controllers.guard`), or nothing for a controller that does not learn."""
    guard = res.meta.get("guard")
    return {} if guard is None else {"guard": guard["events"]}


def summary_rows(spec: SweepSpec, records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per run: grid values, status, max/per-joint MATE, MAAE and RMS, on a tool
    path the tool's error in mm, and for a learning controller how often its guard acted.

    Only a run that succeeded has metrics here: a diverged run's, taken over the few ticks
    before it blew up, would rank it among the best (its own record keeps them).
    """
    rows = []
    for rec in records:
        row: dict[str, Any] = {"id": rec["id"], **{k: rec["point"][k] for k in spec.grid}}
        row["status"] = rec["status"]
        m = (rec.get("metrics") or {}) if rec["status"] == "success" else {}
        for key in ("MATE", "MAAE", "RMS"):
            vals = m.get(key)
            row[f"{key.lower()}_max"] = max(vals) if vals else float("nan")
        if "tool_error_mm" in m:  # a tool path's, beside the joints'
            row["tool_error_mm"] = m["tool_error_mm"]
        for j, val in enumerate(m.get("MATE") or []):
            row[f"mate_{j + 1}"] = val
        if "guard" in rec:  # how often the learning guard acted
            row["guard_actions"] = len(rec["guard"])
        rows.append(row)
    return rows


def summary_csv(spec: SweepSpec, records: list[dict[str, Any]]) -> str:
    """The summary table as CSV text (no timings, so that reruns compare equal)."""
    rows = summary_rows(spec, records)
    cols: list[str] = []
    for r in rows:
        cols += [c for c in r if c not in cols]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({c: _cell(r.get(c, "")) for c in cols})
    return buf.getvalue()


def _cell(x: Any) -> Any:
    if isinstance(x, float):
        return repr(x)
    if isinstance(x, list):
        return json.dumps(x)
    return x
