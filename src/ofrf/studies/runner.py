"""``ofrf run``: a study's steps, cached by content hash, with a manifest and a self-contained HTML report.

Layout of the output folder::

    DIR/manifest.json          versions, inputs, timings and the status of every step
    DIR/report.html            tables, embedded figures, warnings and the study file (opens offline)
    DIR/study.toml             the study file as run
    DIR/steps/<name>/          one folder per step: result.json, tables (.csv, .md), datasets (.nc),
                               figures (.png, .svg) and step.json (the cache record)

A step's *key* is the SHA-256 of everything its result depends on: the
schema and package versions, the step's options, the model with its
parameter values, the excitation, and the keys of the design steps it uses.
A step folder is trusted only when its ``step.json`` carries the same key
and every file it lists has the recorded SHA-256. Steps are computed in a
temporary folder and renamed into place, so an interrupted run (SIGINT,
SIGKILL, power loss aside) never leaves a folder that a later run trusts;
the re-run recomputes exactly the steps that were not finished.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import platform
import shutil
import sys
import time
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from .. import __version__
from ..compute import Compute, cluster, run_tasks, task_cluster
from ..errors import OfrfError, caused_by_interrupt
from ..solve import kernel_tier
from ..status import Status, worst_status
from .base import RunContext, StepOutcome, Writer, no_progress
from .study import SCHEMA_VERSION, LoadedStep, LoadedStudy, load_study

__all__ = ["StepRecord", "RunResult", "run_step", "run_study", "step_key"]

MANIFEST_SCHEMA = "ofrf.run-manifest"
_TABLE_ROWS_IN_RECORD = 400  # rows per table kept in step.json for the report


#: layout of ``steps/<name>/step.json`` (2: with the record's own digest); part of every step's key
_RECORD_VERSION = 2


@dataclass(frozen=True, kw_only=True)
class StepRecord:
    """One step of a run.

    Attributes
    ----------
    name, kind
        As in the study file.
    key
        Content hash (hex SHA-256) of the step's inputs.
    status, message
        The step's worst point status and a one-line message.
    cached
        ``True`` when the result was reused from an earlier run.
    seconds
        Time spent on the step in this run, s (≈ 0 when cached).
    compute_seconds
        Time the computation took when it was done, s.
    folder
        The step's folder.
    files
        File name → SHA-256.
    warnings
        Lines for the report.
    summary
        JSON-ready key results.
    """

    name: str
    kind: str
    key: str
    status: Status
    message: str
    cached: bool
    seconds: float
    compute_seconds: float
    folder: Path
    files: dict[str, str] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    summary: dict[str, Any] = field(default_factory=dict)
    tables: dict[str, list[dict[str, Any]]] = field(default_factory=dict, repr=False)
    figures: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """The manifest entry."""
        return {"name": self.name, "kind": self.kind, "key": self.key, "status": self.status.value,
                "message": self.message, "cached": self.cached, "seconds": self.seconds,
                "compute_seconds": self.compute_seconds, "folder": str(self.folder), "files": self.files,
                "warnings": list(self.warnings)}


@dataclass(frozen=True, kw_only=True)
class RunResult:
    """The outcome of :func:`run_study`.

    Attributes
    ----------
    steps
        One record per step, in study order.
    manifest
        The manifest as written.
    out
        The output folder; ``report`` the HTML report (``None`` when not written).
    """

    steps: tuple[StepRecord, ...]
    manifest: dict[str, Any]
    out: Path
    report: Path | None

    @property
    def status(self) -> Status:
        """The worst step status."""
        return worst_status(s.status for s in self.steps)

    def _repr_html_(self) -> str:
        from ..report.notebook import repr_html

        rows = [{"step": s.name, "kind": s.kind, "status": s.status.value, "cached": "yes" if s.cached else "no",
                 "result": s.message} for s in self.steps]
        return repr_html("RunResult", rows, note=f"{self.out} — report: {self.report}")

    @property
    def computed(self) -> list[str]:
        """Names of the steps computed in this run (not taken from the cache)."""
        return [s.name for s in self.steps if not s.cached]


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def _versions() -> dict[str, str]:
    """The versions a result depends on (read once per process: every step key and manifest write uses them)."""
    from importlib import metadata

    out = {"ofrf": __version__, "python": platform.python_version()}
    for pkg in ("numpy", "scipy", "numba", "xarray", "matplotlib", "pydantic"):
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:  # pragma: no cover - all are dependencies
            out[pkg] = "not installed"
    return out


def step_key(study: LoadedStudy, index: int, dep_keys: dict[str, str]) -> str:
    """Content hash of step ``index``: what its result depends on, canonically serialised.

    Parameters
    ----------
    study
        The loaded study.
    index
        Step index.
    dep_keys
        Keys of the (earlier) design steps, by name.
    """
    from ..excitation.signals import excitation_fields
    from ..files import model_to_dict

    step = study.steps[index]
    versions = _versions()
    payload = {
        "schema": SCHEMA_VERSION,
        "record": _RECORD_VERSION,
        "versions": {k: versions[k] for k in ("ofrf", "numpy", "scipy")},
        "kind": step.spec.kind,
        "spec": step.spec.model_dump(mode="json", exclude={"name"}),
        "model": model_to_dict(step.system),
        "excitation": None if step.excitation is None else excitation_fields(step.excitation),
        "uses": {u: dep_keys[u] for u in step.uses},
        "designs": step.named,
        "files": [_sha256(f) for f in step.spec.data_files(step.base) if f.is_file()],
    }
    text = json.dumps(payload, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _write_json_atomic(path: Path, data: Any) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.part")
    try:
        tmp.write_text(json.dumps(data, indent=2, default=str) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)
        raise


def _record_digest(rec: dict[str, Any]) -> str:
    """SHA-256 of a step record's content (all but its ``digest`` field), in canonical JSON."""
    body = {k: v for k, v in rec.items() if k != "digest"}
    return hashlib.sha256(json.dumps(body, sort_keys=True, separators=(",", ":")).encode("utf-8")).hexdigest()


def _read_record(folder: Path, key: str) -> tuple[dict[str, Any] | None, str | None]:
    """The cache record of a finished step, or ``None`` when absent, stale or damaged; and, when a record was
    there but is not trusted, why (the step is then recomputed and says so)."""
    path = folder / "step.json"
    if not path.is_file():
        return None, None
    try:
        rec = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None, "its cache record could not be read: recomputed"
    if not isinstance(rec, dict) or rec.get("key") != key:
        return None, None  # (stale: the inputs changed)
    if not isinstance(rec.get("files"), dict) or rec.get("digest") != _record_digest(rec):
        return None, "its cache record was modified after it was written (digest mismatch): recomputed"
    for name, digest in rec["files"].items():
        f = folder / name
        if not f.is_file() or _sha256(f) != digest:
            return None, f"its file {name} was modified or removed after it was written: recomputed"
    return rec, None


@contextlib.contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """SIGTERM ends the run as Ctrl-C does: the manifest says ``interrupted`` and finished steps are kept."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def stop(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def _lock(out: Path) -> Iterator[None]:
    """One run per output folder (an advisory lock, released when the process ends, however it ends)."""
    try:
        fh = (out / ".lock").open("a+")
    except OSError as exc:
        raise OfrfError(f"--out {out}: cannot create its lock file .lock ({exc.strerror})") from None
    try:
        try:
            import fcntl

            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except ImportError:  # pragma: no cover - non-POSIX
            pass
        except OSError:
            raise OfrfError(f"{out}: another 'ofrf run' is writing to this folder") from None
        yield
    finally:
        fh.close()


def _clean_stale(steps_dir: Path) -> None:
    for p in steps_dir.glob(".*-*"):
        if p.is_dir() and (p.name.startswith(".tmp-") or p.name.startswith(".old-")):
            shutil.rmtree(p, ignore_errors=True)


def _record(rec: dict[str, Any], folder: Path, cached: bool, seconds: float) -> StepRecord:
    return StepRecord(name=rec["name"], kind=rec["kind"], key=rec["key"], status=Status(rec["status"]),
                      message=rec["message"], cached=cached, seconds=seconds,
                      compute_seconds=float(rec.get("compute_seconds", 0.0)), folder=folder,
                      files=dict(rec["files"]), warnings=tuple(rec.get("warnings", ())),
                      summary=dict(rec.get("summary", {})), tables=dict(rec.get("tables", {})),
                      figures=tuple(rec.get("figures", ())))


ProgressHook = Callable[[str, str, int, int], None]
"""``hook(event, step_name, done, total)``; events ``"start"``, ``"progress"``, ``"cached"``, ``"done"``."""


def run_study(path: str | Path, out: str | Path, *, force: bool = False, report: bool = True,
              progress: ProgressHook | None = None, kinds: Sequence[str] | None = None,
              compute: Compute | None = None) -> RunResult:
    """Run a study file into ``out``, reusing every step whose inputs have not changed.

    Parameters
    ----------
    path
        The study file (TOML, ``version = 1``; :mod:`ofrf.studies.study`).
    out
        Output folder (created if needed).
    force
        Recompute every step.
    report
        Write ``report.html``.
    progress
        Progress hook (see :data:`ProgressHook`).
    kinds
        Run only the steps of these kinds (and the design steps they use); default all.
    compute
        Where the steps run (:class:`ofrf.compute.Compute`); default the study's ``[compute]`` table, else
        this process. On a cluster each step is a task, run as soon as the design steps it uses are done; the
        workers must reach ``out`` (a shared file system). The results are the same.

    Returns
    -------
    RunResult

    Raises
    ------
    ModelError
        The study file is invalid (nothing is computed).
    OfrfError
        The output folder cannot be used.

    Notes
    -----
    A step that raises an unexpected error is recorded as ``failed`` with the
    error, is not cached, and the run goes on; steps that use a design step
    that did not converge are recorded as ``failed`` without being run. On
    ``KeyboardInterrupt`` the manifest is written with ``state =
    "interrupted"`` and the interrupt propagates.
    """
    study = load_study(path)
    where = compute if compute is not None and compute.distributed else (
        study.spec.compute.to_compute() if study.spec.compute is not None else compute)
    selected = _selected(study, kinds)
    outdir = _prepare(Path(out))
    run = _Run(study=study, outdir=outdir, hook=progress or (lambda event, name, done, total: None), force=force)
    report_path = None
    try:
        with _lock(outdir), _sigterm_interrupts():
            _clean_stale(outdir / "steps")
            (outdir / "study.toml").write_text(study.text, encoding="utf-8")
            state = "running"
            try:
                todo = [(i, step) for i, step in enumerate(study.steps) if step.spec.name in selected]
                with cluster(where) as client:
                    if client is None:
                        run.run_here(todo)
                    else:
                        run.run_on(client, todo)
                state = "complete"
            except KeyboardInterrupt:
                state = "interrupted"
                raise
            finally:
                run.write_manifest(state)
                if report and state == "complete":
                    report_path = _write_report(study, outdir, run.records, run.manifest)
    except OSError as exc:  # a read-only folder, a full disk: one line, finished steps kept
        where = f" ({Path(exc.filename).name})" if getattr(exc, "filename", None) else ""
        raise OfrfError(f"--out {outdir}: cannot write{where}: {exc.strerror or exc}") from None
    return RunResult(steps=tuple(run.records), manifest=dict(run.manifest), out=outdir, report=report_path)


def _selected(study: LoadedStudy, kinds: Sequence[str] | None) -> set[str]:
    """Names of the steps to run: all, or those of ``kinds`` and the design steps they use."""
    if kinds is None:
        return {st.spec.name for st in study.steps}
    wanted = [st for st in study.steps if st.spec.kind in kinds]
    if not wanted:
        raise OfrfError(f"{study.path.name}: no step of kind {', '.join(kinds)}")
    return {st.spec.name for st in wanted} | {u for st in wanted for u in st.uses}


def _prepare(outdir: Path) -> Path:
    """The output folder and its ``steps/`` folder, created; one-line errors for a folder that cannot be used."""
    if outdir.exists() and not outdir.is_dir():
        raise OfrfError(f"--out {outdir}: exists and is not a folder")
    try:
        outdir.mkdir(parents=True, exist_ok=True)
        (outdir / "steps").mkdir(exist_ok=True)
    except OSError as exc:
        raise OfrfError(f"--out {outdir}: cannot create the folder ({exc.strerror})") from None
    return outdir


class _Run:
    """The state of one run: the records so far, the designs known, the manifest."""

    def __init__(self, *, study: LoadedStudy, outdir: Path, hook: ProgressHook, force: bool) -> None:
        self.study, self.outdir, self.hook, self.force = study, outdir, hook, force
        self.steps_dir = outdir / "steps"
        self.records: list[StepRecord] = []
        self.by_index: dict[int, StepRecord] = {}
        self.manifest: dict[str, Any] = {}
        self.keys: dict[str, str] = {}
        self.designs: dict[str, dict[str, float]] = {n: dict(v) for n, v in study.spec.designs.items()}
        self.started = datetime.now(timezone.utc).isoformat(timespec="seconds")
        self.t0 = time.perf_counter()

    def write_manifest(self, state: str) -> None:
        """Write ``manifest.json`` atomically (``state``: running, complete or interrupted)."""
        study, records = self.study, self.records
        self.manifest.clear()
        self.manifest.update({
            "schema": MANIFEST_SCHEMA, "schema_version": 1, "state": state,
            "status": worst_status(r.status for r in records).value if records else None,
            "study": {"file": str(study.path), "name": study.spec.name, "sha256": study.sha256,
                      "steps": len(study.steps)},
            "inputs": [{"file": str(p), "sha256": _sha256(p)} for p in study.inputs if p.is_file()],
            "versions": _versions(), "platform": platform.platform(), "command": sys.argv[:1] + sys.argv[1:],
            "started": self.started,
            "finished": None if state == "running" else datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "seconds": time.perf_counter() - self.t0,
            "steps": [r.to_dict() for r in records],
        })
        _write_json_atomic(self.outdir / "manifest.json", self.manifest)

    def prepare(self, index: int, step: LoadedStep) -> tuple[str, Path, str | None] | None:
        """Step ``index``'s key; its record when it is cached or cannot run (then ``None``), else what
        :func:`_compute` needs: ``(key, folder, why the old folder was not trusted)``."""
        name, kind = step.spec.name, step.spec.kind
        key = step_key(self.study, index, self.keys)
        self.keys[name] = key
        folder = self.steps_dir / name
        t0 = time.perf_counter()
        rec, distrust = (None, None) if self.force else _read_record(folder, key)
        missing = [u for u in step.uses if u not in self.designs]
        if rec is not None:
            self.finish(index, _record(rec, folder, True, time.perf_counter() - t0), "cached")
        elif missing:
            self.finish(index, StepRecord(
                name=name, kind=kind, key=key, status=Status.FAILED,
                message=f"not run: design step '{missing[0]}' did not converge", cached=False,
                seconds=0.0, compute_seconds=0.0, folder=folder), "done")
        else:
            self.hook("start", name, 0, 1)
            return key, folder, distrust
        return None

    def finish(self, index: int, r: StepRecord, event: str = "done", distrust: str | None = None) -> None:
        """Record step ``index``'s result (its design, when it is one), then the manifest."""
        if distrust is not None:
            r = replace(r, warnings=(f"step {r.name}: {distrust}",) + tuple(r.warnings))
        self.by_index[index] = r
        self.records[:] = [self.by_index[i] for i in sorted(self.by_index)]
        self.hook(event, r.name, 1, 1)
        if r.kind == "design" and r.status == Status.CONVERGED and "x" in r.summary:
            self.designs[r.name] = {k: float(v) for k, v in r.summary["x"].items()}
        self.write_manifest("running")

    def run_here(self, todo: Sequence[tuple[int, LoadedStep]]) -> None:
        """The steps ``todo``, one after another in this process."""
        for i, step in todo:
            job = self.prepare(i, step)
            if job is not None:
                key, folder, distrust = job
                self.finish(i, _compute(step, key, folder, self.steps_dir, self.designs, self.hook), distrust=distrust)

    def run_on(self, client: Any, todo: Sequence[tuple[int, LoadedStep]]) -> None:
        """The steps ``todo`` on a cluster: each step a task as soon as the design steps it uses are done.

        The workers write the step folders (atomically, as here); a step whose worker is lost is run again
        (:func:`ofrf.compute.run_tasks`).
        """
        waiting = list(todo)
        done: set[str] = set()
        jobs: list[tuple[int, LoadedStep, str | None]] = []  # by task index

        def ready() -> list[tuple[Any, ...]]:
            """The tasks of the waiting steps whose design steps are done (cached steps finish here)."""
            nonlocal waiting
            tasks: list[tuple[Any, ...]] = []
            while True:
                now = [(i, st) for i, st in waiting if all(u in done for u in st.uses)]
                taken = {i for i, _ in now}
                waiting = [(i, st) for i, st in waiting if i not in taken]
                cached = False
                for i, step in now:
                    job = self.prepare(i, step)
                    if job is None:  # cached, or not run: the steps that use it may be ready now
                        done.add(step.spec.name)
                        cached = True
                        continue
                    key, folder, distrust = job
                    jobs.append((i, step, distrust))
                    tasks.append((step, key, folder, self.steps_dir, dict(self.designs), _no_hook))
                if not cached:
                    return tasks

        def finished(j: int, rec: StepRecord) -> list[tuple[Any, ...]]:
            i, step, distrust = jobs[j]
            self.finish(i, rec, distrust=distrust)
            done.add(step.spec.name)
            return ready()

        run_tasks(_compute, ready(), client=client, on_result=finished)
        if waiting:  # pragma: no cover - uses always name earlier steps
            raise OfrfError("internal: a step's design steps never finished")


def _no_hook(event: str, name: str, done: int, total: int) -> None:
    """The progress hook of a step that runs on a worker (its progress is not sent back)."""


def run_step(step: LoadedStep, folder: Path, *, designs: dict[str, dict[str, float]],
             progress: Callable[[int, int], None] | None = None) -> StepOutcome:
    """Run one loaded step into ``folder`` (existing and empty).

    Parameters
    ----------
    step
        The step (spec, system with ``set`` applied, excitation).
    folder
        Its work folder.
    designs
        Design name → parameter values: the study's designs and the earlier design steps' optima.
    progress
        Called as ``progress(done, total)``.
    """
    system = step.system
    spec = step.spec
    if spec.use:
        system = system.with_values(**{**designs[spec.use], **spec.set})
    ctx = RunContext(system=system, excitation=step.excitation, base=step.base, designs=designs,
                     progress=progress or no_progress)
    # (compiled kernels only: a step's files must not depend on which process ran it, see kernel_tier; on a
    # worker, the step's large batches fan out to the whole cluster)
    with kernel_tier("compiled"), task_cluster():
        return spec.run(ctx, Writer(folder))


def _compute(step: LoadedStep, key: str, folder: Path, steps_dir: Path, designs: dict[str, dict[str, float]],
             hook: ProgressHook) -> StepRecord:
    name, kind = step.spec.name, step.spec.kind
    tmp = steps_dir / f".tmp-{name}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    t0 = time.perf_counter()
    try:
        try:
            outcome = run_step(step, tmp, designs=designs,
                               progress=lambda done, total: hook("progress", name, done, total))
        except (KeyboardInterrupt, SystemExit):
            raise
        except Exception as exc:  # recorded, not cached; the run goes on
            if caused_by_interrupt(exc):
                raise KeyboardInterrupt from exc
            msg = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
            took = time.perf_counter() - t0
            return StepRecord(name=name, kind=kind, key=key, status=Status.FAILED, message=msg, cached=False,
                              seconds=took, compute_seconds=took, folder=folder, warnings=(f"step failed: {msg}",))
        seconds = time.perf_counter() - t0
        files = {f: _sha256(tmp / f) for f in outcome.files}
        tables = {k: v[:_TABLE_ROWS_IN_RECORD] for k, v in outcome.tables.items()}
        rec = {"name": name, "kind": kind, "key": key, "status": outcome.status.value, "message": outcome.message,
               "summary": outcome.summary, "files": files, "tables": tables, "figures": outcome.figures,
               "warnings": outcome.warnings, "compute_seconds": seconds,
               "computed_at": datetime.now(timezone.utc).isoformat(timespec="seconds")}
        rec = json.loads(json.dumps(rec, default=str))  # (the digest covers exactly what is written)
        rec["digest"] = _record_digest(rec)
        (tmp / "step.json").write_text(json.dumps(rec, indent=2) + "\n", encoding="utf-8")
        old = None
        if folder.exists():
            old = steps_dir / f".old-{name}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
            folder.rename(old)
        tmp.rename(folder)
        tmp = None  # published
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return _record(rec, folder, False, time.perf_counter() - t0)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _write_report(study: LoadedStudy, outdir: Path, records: list[StepRecord], manifest: dict[str, Any]) -> Path:
    from ..report.html import Section, write_report

    overview = [{"step": r.name, "kind": r.kind, "status": r.status.value, "result": r.message,
                 "cached": r.cached, "compute time (s)": round(r.compute_seconds, 3)} for r in records]
    warnings = [f"{r.name}: {w}" for r in records for w in r.warnings]
    v = manifest["versions"]
    sections = [Section("Steps", rows=overview, warnings=warnings[:50] + (
        [f"… and {len(warnings) - 50} more warnings (see manifest.json)"] if len(warnings) > 50 else []),
        text=[study.spec.description] if study.spec.description else [])]
    for r in records:
        text = [f"{r.kind}: {r.message}", f"files: steps/{r.name}/ — " + ", ".join(sorted(r.files))]
        tables = list(r.tables.items())
        sections.append(Section(f"{r.name} ({r.kind})", text=text, rows=tables[0][1] if tables else [],
                                figures=[r.folder / f for f in r.figures], warnings=list(r.warnings)))
        sections += [Section(f"{r.name}: {tname}", rows=rows) for tname, rows in tables[1:]]
    sections.append(Section("Run", rows=[{"item": k, "value": val} for k, val in v.items()] + [
        {"item": "study sha256", "value": study.sha256}, {"item": "started", "value": manifest["started"]},
        {"item": "seconds", "value": round(manifest["seconds"], 3)}],
        code=[(study.path.name, study.text)]))
    title = study.spec.name or study.path.stem
    return write_report(outdir / "report.html", title, sections,
                        subtitle=f"ofrf {__version__} — {len(records)} steps, status "
                                 f"{manifest['status']}; every figure and table below is in this file")
