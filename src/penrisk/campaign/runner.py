"""Running a campaign: chunks on disk as they finish, resume, dask, one atomic result file.

While a campaign runs, each finished chunk is written (atomically) into
``RESULT.nc.partial/`` beside the result, with a manifest of what is being run.  The
result itself (netCDF4 through h5netcdf, written by this process only) is written under a
temporary name beside it: on one machine as the chunks are computed, on a dask cluster or
in a run that grows (``--until-halfwidth``) when every chunk is there.  When it is whole
it becomes ``RESULT.nc`` by an atomic rename; then the partial directory goes.  Killing
the run at any moment therefore loses at most the chunks in flight (on one machine, the
chunks computed together in about a second, and those of the batch before while they are
saved: see :func:`_run_serial`), and ``--resume`` continues from the chunks on disk.  Because every
row depends only on the config, the seed and its index, the result's data variables equal
an uninterrupted run's exactly, whatever the chunking, thread count or cluster.

A run holds an OS lock (``flock``) on ``.RESULT.nc.lock`` beside the result while it runs:
a second run (or ``--resume``) of the same result is refused naming the live run's pid, and
a run killed by any signal releases it with its process.  Holding the lock, a run removes
the temporary files an earlier, killed run of the same result left.  Every output fault (a
read-only or missing directory, a directory in the way, a full disk) is an
:class:`~penrisk.errors.OutputError` naming the path, found before any work where it can be.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import json
import math
import os
import pickle
import re
import shutil
import sys
import threading
import time
from pathlib import Path

import numpy as np

from penrisk.campaign.config import CampaignConfig, off_vertical_inputs
from penrisk.campaign.engine import (FAILURE_MODES, Plan, compute_chunk, run_sample, sample_rows,
                                     variable_attrs)
from penrisk.core.quantities import dataset_attrs
from penrisk.io.progress import compile_notice, progress_bar
from penrisk.errors import InputError
from penrisk.io.files import check_writable, output_error, unreadable_part

_BOOL = ("rock_hit", "bottomed", "timed_out", "diverged", "success", "tolerance_missed",
         "stopped_on_ice", "ricochet")
_PLANS: dict[str, Plan] = {}


class ResumeError(InputError):
    """A run cannot start or resume as asked; the message says why and what to do."""


class RunLockedError(ResumeError):
    """Another live penrisk run is writing this result (it holds the result's lock)."""


class ClusterError(ResumeError):
    """The dask scheduler named by ``--dask`` cannot be reached."""


DASK_TIMEOUT_S = 5.0
"""How long a run waits for a dask scheduler to answer (``PENRISK_DASK_TIMEOUT`` or
``--dask-timeout`` to change it)."""


def partial_dir(out_path: Path) -> Path:
    return out_path.with_name(out_path.name + ".partial")


def lock_path(out_path: Path) -> Path:
    """The lock file of a result: ``.NAME.lock`` beside it."""
    out_path = Path(out_path)
    return out_path.with_name(f".{out_path.name}.lock")


@contextlib.contextmanager
def _run_lock(out_path: Path):
    """Hold the result's lock (flock, released by the OS when the process dies) for the block.

    Raises :class:`RunLockedError` naming the holder's pid when a live process holds it."""
    try:
        import fcntl
    except ImportError:  # no flock here (Windows): run unlocked
        yield
        return
    path = lock_path(out_path)
    while True:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise output_error(path, exc, f"a run keeps its lock file beside {out_path}") from exc
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            holder = _lock_holder(fd)
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                who = f"pid {holder}" if holder else "pid unknown"
                raise RunLockedError(
                    f"{out_path} is being written by another penrisk run ({who}, holding "
                    f"{path}); wait for it to finish, or stop it"
                    + (f" (kill {holder})" if holder else "")
                    + " and continue it with --resume") from None
            print(f"warning: cannot lock {path} ({os.strerror(exc.errno or 0)}): a second run "
                  f"of {out_path} would not be refused", file=sys.stderr)
            fd = None  # a file system without flock: run unlocked
            break
        try:  # a holder that finished removed the file we opened: lock the one there now
            st, here = os.fstat(fd), os.stat(path)
            same = (st.st_ino, st.st_dev) == (here.st_ino, here.st_dev)
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    if fd is None:
        yield
        return
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(path)
        os.close(fd)


def _lock_holder(fd: int) -> int | None:
    try:
        return int(os.pread(fd, 32, 0).decode().strip())
    except (OSError, ValueError):
        return None


def _remove_orphans(out_path: Path, part: Path) -> None:
    """Remove the temporary files an earlier run of ``out_path`` left when it was killed.

    Called holding the lock, so no live run of this result owns them: the result's
    ``.NAME.PID.tmp`` beside it and every ``.*.tmp`` in its partial directory."""
    own = re.compile(rf"\.{re.escape(out_path.name)}\.\d+\.tmp")
    found = []
    with contextlib.suppress(OSError):
        found += [q for q in out_path.parent.iterdir() if own.fullmatch(q.name)]
    if part.is_dir():
        with contextlib.suppress(OSError):
            found += [q for q in part.iterdir()
                      if q.name.startswith(".") and q.name.endswith(".tmp")]
    removed = []
    for q in found:
        with contextlib.suppress(OSError):
            q.unlink()
            removed.append(str(q))
    if removed:
        print(f"removed {len(removed)} temporary file(s) left by an earlier run of {out_path} "
              f"that was killed: {', '.join(removed)}", file=sys.stderr)


def _manifest(cfg: CampaignConfig) -> dict:
    from penrisk import __version__
    from penrisk.effects.registry import core_source_digest
    return {"config_hash": cfg.hash, "config_path": str(cfg.path), "seed": cfg.seed,
            "samples": cfg.samples, "sampler": cfg.sampler, "chunk_size": cfg.chunk_size,
            "penrisk_version": __version__, "core_digest": core_source_digest(),
            "text_hash": hashlib.sha256(cfg.text.encode()).hexdigest(),
            "depends": [list(d) for d in cfg.depends], "overrides": cfg.overrides}


def _what_changed(old: dict, new: dict) -> str:
    """The config's text, a file it depends on, or the command line's model options."""
    parts = []
    if old.get("text_hash") != new["text_hash"]:
        parts.append("the config file's content")
    before = dict(map(tuple, old.get("depends", [])))
    after = dict(map(tuple, new["depends"]))
    for path in sorted(set(before) | set(after)):
        if path not in after:
            parts.append(f"{path} (no longer used)")
        elif path not in before:
            parts.append(f"{path} (newly used)")
        elif before[path] != after[path]:
            parts.append(f"{path} (edited)")
    if old.get("overrides", "") != new["overrides"]:
        parts.append("the model options on the command line")
    return ", ".join(parts) or "the config file's content"


def _plan(cfg: CampaignConfig) -> Plan:
    # Keyed on the whole config object, not the file hash: a config changed in code
    # (samples, sampler, ...) keeps its text but is another plan.
    key = hashlib.sha256(pickle.dumps(cfg)).hexdigest()
    if key not in _PLANS:
        _PLANS.clear()  # one campaign at a time per process: keep memory flat
        _PLANS[key] = Plan(cfg)
    return _PLANS[key]


def chunk_task(cfg: CampaignConfig, i0: int, i1: int) -> dict[str, np.ndarray]:
    """What a dask worker runs: one chunk on one thread (never the parallel kernel there)."""
    return compute_chunk(cfg, i0, i1, parallel=False, plan=_plan(cfg))


def run_campaign(cfg: CampaignConfig, out_path: str | Path, *, resume: bool = False,
                 overwrite: bool = False, dask: str | None = None, progress: bool = True,
                 until_halfwidth: float | None = None, max_samples: int | None = None,
                 dask_timeout: float | None = None) -> Path:
    """Run ``cfg`` into ``out_path``; see the module docstring for the guarantees.

    Parameters
    ----------
    resume : continue an interrupted run from its chunks on disk
    overwrite : replace an existing finished result
    dask : ``"local:N"`` for a LocalCluster of N worker processes, or a scheduler address
        ``"tcp://HOST:8786"``; None runs here on numba's threads
    until_halfwidth : keep doubling the samples until the 95 % interval on every success
        probability is at most this wide on each side (random and sobol samplers)
    max_samples : the most samples ``until_halfwidth`` may reach
    dask_timeout : float, optional
        seconds to wait for a dask scheduler (default ``PENRISK_DASK_TIMEOUT`` or
        :data:`DASK_TIMEOUT_S`)

    Raises
    ------
    RunLockedError
        another live run is writing ``out_path``
    penrisk.errors.OutputError
        ``out_path`` cannot be written (found before any work where it can be)
    ClusterError
        the dask scheduler does not answer within ``dask_timeout``
    """
    out_path = Path(out_path)
    if until_halfwidth is not None and cfg.sampler == "lhs":
        raise ResumeError("--until-halfwidth needs the random or sobol sampler: a Latin hypercube "
                          "cannot grow without changing every row")
    check_writable(out_path, "the result", overwrite=True)
    with _run_lock(out_path):
        _remove_orphans(out_path, partial_dir(out_path))
        return _run_locked(cfg, out_path, resume=resume, overwrite=overwrite, dask=dask,
                           progress=progress, until_halfwidth=until_halfwidth,
                           max_samples=max_samples, dask_timeout=dask_timeout)


def _run_locked(cfg, out_path, *, resume, overwrite, dask, progress, until_halfwidth,
                max_samples, dask_timeout) -> Path:
    part = partial_dir(out_path)
    if out_path.exists() and not part.exists():
        if resume:
            _check_finished(cfg, out_path)
            print(f"{out_path} is already finished; nothing to resume", file=sys.stderr)
            return out_path
        if not overwrite:
            raise ResumeError(f"{out_path} exists; pass --overwrite to replace it")
    if part.exists():
        if not resume:
            raise ResumeError(f"an interrupted run of this result is in {part}: pass --resume to "
                              "continue it, or delete that directory to start afresh")
        _check_manifest(cfg, part, growing=until_halfwidth is not None)
        _drop_damaged_chunks(cfg, part)
    # Connect before anything lands on disk: a bad cluster address leaves nothing behind.
    client, cluster = _connect(dask, dask_timeout) if dask else (None, None)
    result = None
    try:
        try:
            _make_partial(part, cfg)
            fresh = _Fresh()
            if client is None and until_halfwidth is None:
                # On one machine, at a size known before the start, the result file is
                # written as the chunks are computed (see _ResultFile), not all at the end.
                result = _ResultFile(cfg, out_path, part)
            cfg = _run_growing(cfg, part, client, progress, fresh, result, until_halfwidth,
                               max_samples)
        finally:  # the cluster's workers are not kept through the assembly
            if client is not None:
                client.close()
            if cluster is not None:
                cluster.close()
        _assemble(cfg, part, out_path, fresh, result)
    finally:
        if result is not None:
            result.discard()
    shutil.rmtree(part)
    return out_path


def _make_partial(part: Path, cfg: CampaignConfig) -> None:
    try:
        part.mkdir(exist_ok=True)
    except OSError as exc:
        raise output_error(part, exc) from exc
    _write_manifest(part, cfg)


def _run_growing(cfg, part, client, progress, fresh, result, until_halfwidth, max_samples):
    """The chunks of ``cfg``; with ``until_halfwidth``, doubled until the widest interval is
    that narrow (or ``max_samples``).  Returns the config of the size it ran."""
    while True:
        _run_chunks(cfg, part, client, progress, fresh, result)
        if until_halfwidth is None:
            return cfg
        width = _max_halfwidth(cfg, part)
        limit = max_samples or 100 * cfg.samples
        if width <= until_halfwidth or cfg.samples >= limit:
            if width > until_halfwidth:
                print(f"stopped at {cfg.samples} samples (max): half-width {width:.4f} > "
                      f"{until_halfwidth}", file=sys.stderr)
            return cfg
        grown = min(limit, 2 * cfg.samples)
        grown = int(math.ceil(grown / cfg.chunk_size) * cfg.chunk_size) if grown < limit else limit
        if progress:
            print(f"half-width {width:.4f} > {until_halfwidth}: growing to {grown} samples",
                  file=sys.stderr)
        cfg = cfg.with_overrides(samples=grown)
        fresh.prune(_chunk_file(part, k, i0, i1) for k, i0, i1 in _chunks(cfg))
        _write_manifest(part, cfg)


def _chunks(cfg: CampaignConfig):
    for k, i0 in enumerate(range(0, cfg.samples, cfg.chunk_size)):
        yield k, i0, min(cfg.samples, i0 + cfg.chunk_size)


def _chunk_file(part: Path, k: int, i0: int, i1: int) -> Path:
    return part / f"chunk_{k:06d}_{i0}_{i1}.npz"


class _Fresh(dict):
    """The arrays of the chunks this run computed, by chunk file, up to
    :data:`FRESH_MAX_BYTES`, where the result is assembled at the end (a dask run, or one
    that grows): from them rather than from their files (reading back the 100 chunks of a
    10^6-sample campaign took 0.8 s under cProfile).  On one machine at a fixed size the
    result is written as the chunks come (:class:`_ResultFile`), and none are kept."""

    def __init__(self):
        super().__init__()
        self.nbytes = 0

    def keep(self, path: Path, arrays: dict) -> None:
        size = sum(a.nbytes for a in arrays.values())
        if self.nbytes + size <= FRESH_MAX_BYTES:
            # Copies: a chunk computed with others is a view that would hold them all.
            self[path] = {name: np.array(a) for name, a in arrays.items()}
            self.nbytes += size

    def prune(self, paths) -> None:
        """Forget the chunks not among ``paths`` (a grown run names its last chunk anew)."""
        for path in set(self) - set(paths):
            self.nbytes -= sum(a.nbytes for a in self.pop(path).values())


FRESH_MAX_BYTES = 2**28
"""The most bytes of computed chunks a run keeps for the result (a 10^6-sample Mars
campaign's are about 190 MB: its peak resident memory went from 420 to 548-555 MiB); the
rest is read back from their files, so a larger run's memory stays flat beyond it."""


def _run_chunks(cfg, part, client, progress, fresh, result=None):
    todo = [(k, i0, i1) for k, i0, i1 in _chunks(cfg) if not _chunk_file(part, k, i0, i1).exists()]
    done = cfg.samples - sum(i1 - i0 for _, i0, i1 in todo)
    if not todo:
        return
    compile_notice(cfg.model, enabled=progress and client is None,
                   planar=bool(off_vertical_inputs(cfg)))
    bar = progress_bar(cfg.samples, cfg.name, enabled=progress, initial=done)
    try:
        if client is None:
            _run_serial(cfg, part, todo, bar, fresh, result)
        else:
            from distributed import as_completed
            futures = {client.submit(chunk_task, cfg, i0, i1, pure=False): (k, i0, i1)
                       for k, i0, i1 in todo}
            for fut in as_completed(futures):
                k, i0, i1 = futures[fut]
                path = _chunk_file(part, k, i0, i1)
                chunk = fut.result()
                _save_chunk(path, chunk)  # written here, by the client
                fresh.keep(path, chunk)
                bar.update(i1 - i0)
                del fut
    finally:
        bar.close()


def _run_serial(cfg, part, todo, bar, fresh, result=None):
    """The chunks of ``todo`` on this machine, in batches (:func:`_next_batch`), each batch
    sampled on a second thread while the kernel runs the one before.

    Sampling is NumPy and SciPy work on one core (1.75 s of a 10^6-sample Mars campaign,
    a tenth of its time), which left the other core idle; the vertical kernel releases
    the GIL and its threads share the work as they go (:func:`penrisk.core.kernel.run_batch`),
    so the sampling now fills the time the kernel's threads leave.  Sampled ahead are the
    campaigns under step control on vertical impacts only: on a fixed step, sampling
    measures each sample's stability limit, with the effects' parallel kernel where there
    are effects, which must not run beside another parallel kernel; the planar kernels
    hold the GIL.  The results do not depend on it (every row is a function of the config,
    the seed and its index alone).

    A batch's chunks are saved, and its rows written into the result file (``result``, a
    :class:`_ResultFile`), on the same helper thread while the kernel runs the batch after
    it: on the 10^6-sample Mars campaign the kernel had waited 0.66 s (under cProfile) for
    the chunks' files, and the result's assembly took 1.0 s after the last batch.  A kill
    loses the batch in flight, the next one's samples, and in the first tens of
    milliseconds of a batch the chunks of the one before, not yet saved."""
    from concurrent.futures import ThreadPoolExecutor

    plan = _plan(cfg)
    ahead = cfg.solver.adaptive and not off_vertical_inputs(cfg)
    per_sample_s = None

    def take():
        batch = _next_batch(todo, per_sample_s)
        del todo[:len(batch)]
        return batch

    def sampled(batch):
        return sample_rows(cfg, batch[0][1], batch[-1][2], plan)

    def save(chunks, i0, i1, arrays):
        for path, chunk in chunks:
            _save_chunk(path, chunk)
        if result is not None:
            result.write(i0, i1, arrays)

    def saved(future, rows):
        # The save's error, if any, is raised here; the progress counts saved rows.
        future.result()
        bar.update(rows)

    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="penrisk-helper") as pool:
        coming = None
        saving = None
        try:
            batch = take()
            start = time.perf_counter()
            sample = sampled(batch)
            while batch:
                if ahead:
                    # The next batch is chosen now, at the speed of the batch before this
                    # one (otherwise after this one, at its own speed).
                    following = take() if todo else []
                    if following:
                        coming = pool.submit(sampled, following)
                    start = time.perf_counter()  # the kernel's time alone: sampling overlaps
                i0, i1 = batch[0][1], batch[-1][2]
                arrays = run_sample(cfg, sample)
                per_sample_s = (time.perf_counter() - start) / (i1 - i0)
                if saving is not None:
                    saved(*saving)
                    saving = None
                chunks = [(_chunk_file(part, k, c0, c1),
                           {name: a[c0 - i0:c1 - i0] for name, a in arrays.items()})
                          for k, c0, c1 in batch]
                saving = (pool.submit(save, chunks, i0, i1, arrays), i1 - i0)
                if result is None:
                    for path, chunk in chunks:
                        fresh.keep(path, chunk)
                if not ahead:
                    following = take() if todo else []
                    start = time.perf_counter()  # sampling and kernel: they run in turn
                batch = following
                if batch:
                    sample = coming.result() if ahead else sampled(batch)
                coming = None
            if saving is not None:
                saved(*saving)
                saving = None
        finally:
            if coming is not None:
                coming.cancel()


BATCH_S = 1.0
"""About how long the serial runner's kernel may run on one batch [s]: consecutive chunks
are computed together up to that (see :func:`_next_batch`), then saved one by one."""
BATCH_MAX_SAMPLES = 2**17
"""The most samples computed together (the rows and results of 2^17 samples take about
60 MB; sampled ahead and saved behind, three batches' are held at once: the one the
kernel runs, the next one's rows and the last one's results)."""


def _next_batch(todo, per_sample_s):
    """The consecutive chunks at the head of ``todo`` that the serial runner computes in
    one call: one at first, then as many as fit in :data:`BATCH_S` at ``per_sample_s``,
    the speed a call before ran (at most :data:`BATCH_MAX_SAMPLES`; the runner chooses
    each batch as the kernel starts on the one before, to sample it meanwhile).

    Every chunk costs fixed work (sampling, one kernel call per kernel variant, i.e.
    homogeneous ground and each number of layers, and the threads' ends, which then waited
    for the slower one): on the 10^6-sample Mars campaign in chunks of 10^4, 1.8 s of 19
    against chunks of 5x10^4.  Chunks computed together are saved one by one as before,
    and their numbers are the same: every row depends only on the config, the seed and its
    index.  What a kill loses is the call in flight, about BATCH_S of work (and the batch
    before while its chunks are saved)."""
    batch = [todo[0]]
    if per_sample_s is None:
        return batch
    budget = min(BATCH_MAX_SAMPLES, BATCH_S / max(per_sample_s, 1e-12))
    for k, i0, i1 in todo[1:]:
        if i0 != batch[-1][2] or i1 - batch[0][1] > budget:
            break
        batch.append((k, i0, i1))
    return batch


def _resume_hint(part: Path) -> str:
    return (f"the finished chunks are kept in {part}: make room (or fix the cause) and "
            "continue with --resume")


def _save_chunk(path: Path, arrays: dict) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, path)
    except OSError as exc:
        raise output_error(path, exc, _resume_hint(path.parent)) from exc
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


def _read_chunk(path: Path, n: int) -> dict[str, np.ndarray]:
    """A chunk's arrays; ValueError (with what is wrong) when it is damaged."""
    try:
        with np.load(path) as z:
            arrays = {name: z[name] for name in z.files}
    except FileNotFoundError:
        raise
    except Exception as exc:  # zipfile, zlib and numpy raise many kinds for bad bytes
        raise ValueError(f"{type(exc).__name__}: {exc}") from None
    bad = [name for name, a in arrays.items() if a.shape[:1] != (n,)]
    if not arrays or bad:
        raise ValueError(f"{', '.join(bad) or 'no arrays'}: not {n} rows")
    return arrays


def _drop_damaged_chunks(cfg, part) -> None:
    """Resume: delete a chunk on disk that does not read back whole, so that it is computed
    again (rows depend only on the config, the seed and their index: the same numbers)."""
    for k, i0, i1 in _chunks(cfg):
        path = _chunk_file(part, k, i0, i1)
        if not path.exists():
            continue
        try:
            _read_chunk(path, i1 - i0)
        except ValueError as exc:
            try:
                path.unlink()
            except OSError as err:
                raise output_error(path, err, "it is damaged: delete it and resume") from err
            print(f"{path.name} is damaged ({exc}): computing it again", file=sys.stderr)


def _load_chunks(cfg, part, fresh=None, skip=frozenset()):
    for k, i0, i1 in _chunks(cfg):
        if (i0, i1) in skip:
            continue
        path = _chunk_file(part, k, i0, i1)
        if fresh is not None and path in fresh:
            yield i0, i1, fresh.pop(path)
            continue
        try:
            arrays = _read_chunk(path, i1 - i0)
        except (OSError, ValueError) as exc:
            raise ResumeError(f"chunk {path} cannot be read ({exc}); continue with --resume "
                              "to compute it again") from None
        yield i0, i1, arrays


def _write_manifest(part: Path, cfg: CampaignConfig) -> None:
    tmp = part / ".manifest.json.tmp"
    try:
        tmp.write_text(json.dumps(_manifest(cfg), indent=2))
        os.replace(tmp, part / "manifest.json")
    except OSError as exc:
        raise output_error(part / "manifest.json", exc, _resume_hint(part)) from exc
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


def _check_manifest(cfg: CampaignConfig, part: Path, growing: bool) -> None:
    try:
        old = json.loads((part / "manifest.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        raise ResumeError(f"{part} has no readable manifest.json; delete it to start afresh") from None
    new = _manifest(cfg)
    # The penrisk version and its core sources too: chunks of another version, or of
    # another build of the same version (a development install), may hold other numbers.
    changed = [k for k in ("config_hash", "seed", "samples", "sampler", "chunk_size",
                           "penrisk_version", "core_digest")
               if old.get(k) != new[k] and not (growing and k == "samples")]
    if changed:
        details = ", ".join(_what_changed(old, new) if k == "config_hash"
                            else "penrisk's model code (its core sources)" if k == "core_digest"
                            else f"{k} ({old.get(k)} -> {new[k]})" for k in changed)
        raise ResumeError(f"cannot resume {part}: {details} changed since the interrupted run; "
                          "run with the same config, seed and --samples, or delete the directory")


def _check_finished(cfg: CampaignConfig, out_path: Path) -> None:
    import h5netcdf
    problem = unreadable_part(out_path)
    if problem:
        raise ResumeError(f"{out_path} cannot be read back whole ({problem}): it is damaged, "
                          "or not a result of penrisk run; pass --overwrite to run the "
                          "campaign again into it")
    with h5netcdf.File(out_path, "r") as f:
        attrs = dict(f.attrs)
    changed = [name for name, a, b in (("the config file's content", attrs.get("config_hash"), cfg.hash),
                                       ("seed", attrs.get("seed"), cfg.seed),
                                       ("samples", attrs.get("samples"), cfg.samples))
               if a is not None and _plain(a) != b]
    if changed:
        raise ResumeError(f"{out_path} is a finished result of a different run ({', '.join(changed)} "
                          "differ); pass --overwrite to replace it")


def _plain(v):
    return v.item() if hasattr(v, "item") else v


def check_result_file(path: str | Path) -> None:
    """Refuse a campaign result that is missing, not one, or damaged, before it is used.

    Raises :class:`~penrisk.campaign.query.ResultError`: for a missing or foreign file with
    :func:`~penrisk.campaign.query.open_result`'s message; for a file with random bytes in
    it (a variable that does not read back) naming the file and the variable."""
    from penrisk.campaign.query import ResultError, open_result
    open_result(path).close()
    problem = unreadable_part(path)
    if problem:
        raise ResultError(f"{path} is damaged: {problem}; its numbers cannot be trusted: run "
                          f"the campaign again into it (penrisk run CAMPAIGN.toml -o {path} "
                          "--overwrite)")


def _dask_timeout(value: float | None) -> float:
    if value is None:
        text = os.environ.get("PENRISK_DASK_TIMEOUT", "").strip()
        try:
            value = float(text) if text else DASK_TIMEOUT_S
        except ValueError:
            raise ResumeError(f"PENRISK_DASK_TIMEOUT={text!r}: give the seconds to wait for a "
                              "dask scheduler, e.g. 5") from None
    if not (value > 0 and math.isfinite(value)):
        raise ResumeError(f"dask timeout {value!r}: give a positive number of seconds")
    return float(value)


def _connect(address: str, timeout: float | None = None):
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ResumeError("--dask needs dask.distributed: pip install 'penrisk[dask]'") from None
    if address.startswith("local:"):
        try:
            n = int(address.split(":", 1)[1])
        except ValueError:
            raise ResumeError(f"--dask {address!r}: use local:N with N worker processes, "
                              "or tcp://HOST:PORT") from None
        if n < 1:  # a cluster without workers would wait for one forever
            raise ResumeError(f"--dask {address!r}: a local cluster needs at least one worker "
                              "process (local:N with N >= 1)")
        # One numba thread per worker process: parallelism comes from the processes, and a
        # parallel kernel inside a dask worker would fight its threads.  Set through the
        # nanny's env, never in this process: numba refuses a changed NUMBA_NUM_THREADS
        # once its threads have started.
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, env={"NUMBA_NUM_THREADS": "1"})
        return Client(cluster), cluster
    if not address.startswith(("tcp://", "tls://", "inproc://", "ucx://")):
        raise ResumeError(f"--dask {address!r}: use local:N or a scheduler address like tcp://HOST:8786")
    timeout = _dask_timeout(timeout)
    try:
        return Client(address, timeout=timeout), None
    except (OSError, ValueError) as exc:  # TimeoutError is an OSError
        raise ClusterError(f"--dask {address}: no dask scheduler answered there within "
                           f"{timeout:g} s ({type(exc).__name__}: {exc}); start one (`dask "
                           "scheduler`) or check the host and port; on a slow network give "
                           "it longer with --dask-timeout S (or PENRISK_DASK_TIMEOUT)") from None


def _max_halfwidth(cfg: CampaignConfig, part: Path) -> float:
    from penrisk.campaign.stats import success_interval
    cells = {}
    for _, _, arr in _load_chunks(cfg, part):
        key = arr["terrain"].astype(np.int64) * 10_000 + arr["design"]
        for c in np.unique(key):
            m = key == c
            s, r = cells.setdefault(int(c), ([], []))
            s.append(arr["success"][m])
            r.append(arr["replicate"][m])
    worst = 0.0
    for s, r in cells.values():
        lo, hi = success_interval(np.concatenate(s), np.concatenate(r), cfg.sampler)[1:]
        worst = max(worst, (hi - lo) / 2.0)
    return worst


class _ResultFile:
    """The result file while it is written: under a temporary name beside the result,
    renamed into place by :meth:`finish`, removed by :meth:`discard` if it never is.  Rows
    are written a whole campaign chunk or a run of consecutive ones at a time
    (:meth:`write`), in any order; :attr:`written` holds each chunk's ``(i0, i1)``."""

    def __init__(self, cfg: CampaignConfig, out_path: Path, part: Path):
        import h5netcdf

        self.cfg, self.out_path, self.part = cfg, out_path, part
        self.tmp = out_path.with_name(f".{out_path.name}.{os.getpid()}.tmp")
        # The helper thread writes while the main thread may discard (a second Ctrl-C can
        # cut short the wait for the helper): one at a time, and no write once closed.
        self.lock = threading.Lock()
        self.file = None
        self.attrs = variable_attrs(_plan(cfg))
        self.variables = {}
        self.written = set()
        # HDF5 chunks of the campaign's own chunk size: each campaign chunk then fills
        # whole HDF5 chunks, written and compressed once.  (Chunks of 65536 rows took
        # every 10^4-row write as a read, decompress and recompress of a partly written
        # chunk: 2.6 s of a 10^5-sample run, most of the file's writing.)
        self.chunk = min(cfg.samples, cfg.chunk_size, 2**20)
        try:
            self.file = h5netcdf.File(self.tmp, "w")
            self.file.dimensions = {"sample": cfg.samples}
        except OSError as exc:  # h5py names no errno, only its message
            self.discard()
            raise output_error(out_path, exc, _resume_hint(part)) from exc
        except BaseException:
            self.discard()
            raise

    def write(self, i0: int, i1: int, arrays: dict) -> None:
        """Rows ``i0..i1`` (whole campaign chunks) of every variable."""
        size = self.cfg.chunk_size
        assert i0 % size == 0 and (i1 % size == 0 or i1 == self.cfg.samples), (i0, i1)
        with self.lock:
            if self.file is None:
                raise RuntimeError(f"{self.tmp} is closed")
            self._write(i0, i1, arrays)
        self.written.update((c0, min(c0 + size, self.cfg.samples))
                            for c0 in range(i0, i1, size))

    def _write(self, i0: int, i1: int, arrays: dict) -> None:
        try:
            for name, a in arrays.items():
                if name == "sample":
                    dtype = np.int64
                elif name in _BOOL:
                    dtype = np.int8
                else:
                    dtype = a.dtype
                if name not in self.variables:
                    self._create(name, dtype)
                self.variables[name][i0:i1] = a.astype(dtype)
        except OSError as exc:  # a full disk, ...
            raise output_error(self.out_path, exc, _resume_hint(self.part)) from exc

    def _create(self, name: str, dtype) -> None:
        # Flags, classes and counts shrink 5-100x under gzip; the sampled and simulated
        # floats only to 0.83 of their size, for most of the writing time (25 ms per 10^5
        # values): they are stored as they are.  Every chunk carries a Fletcher-32
        # checksum, so that damaged bytes are an error on reading, never numbers (gzip
        # alone caught that only for what it compressed).
        packed = ({"compression": "gzip", "compression_opts": 1, "shuffle": True}
                  if np.dtype(dtype).kind in "biu" else {})
        v = self.file.create_variable(name, ("sample",), dtype, chunks=(self.chunk,),
                                      fletcher32=True, **packed)
        for k, val in self.attrs.get(name, {"units": "1", "long_name": name}).items():
            v.attrs[k] = val
        self.variables[name] = v

    def finish(self, attrs: dict) -> None:
        with self.lock:
            try:
                self.file.attrs.update(attrs)
                file, self.file = self.file, None
                file.close()
                os.replace(self.tmp, self.out_path)
            except OSError as exc:
                raise output_error(self.out_path, exc, _resume_hint(self.part)) from exc

    def discard(self) -> None:
        """Close and remove the temporary file, unless :meth:`finish` renamed it."""
        with self.lock:
            file, self.file = self.file, None
            with contextlib.suppress(Exception):
                if file is not None:
                    file.close()
            with contextlib.suppress(OSError):
                self.tmp.unlink()


def _assemble(cfg: CampaignConfig, part: Path, out_path: Path, fresh=None,
              result: _ResultFile | None = None) -> None:
    """Write the chunks not yet in ``result`` into it (a new :class:`_ResultFile` if none),
    those in ``fresh`` (a :class:`_Fresh`) from memory, the others from their files, then
    rename it into place."""
    from penrisk import __version__

    own = result is None
    if own:
        result = _ResultFile(cfg, out_path, part)
    try:
        # Chunks are written in runs of at least 2^17 rows: a write costs about 1.4 ms
        # whatever its size (a 10^6-sample campaign made 3000 of them, 4 s).
        pending: list[tuple[int, int, dict]] = []

        def flush():
            if pending:
                result.write(pending[0][0], pending[-1][1],
                             {name: np.concatenate([a[name] for _, _, a in pending])
                              for name in pending[0][2]})
                pending.clear()

        for i0, i1, arrays in _load_chunks(cfg, part, fresh, skip=frozenset(result.written)):
            if pending and pending[-1][1] != i0:
                flush()
            pending.append((i0, i1, arrays))
            if i1 - pending[0][0] >= 2**17:
                flush()
        flush()
        result.finish(_provenance(cfg, _plan(cfg), __version__))
    finally:
        if own:
            result.discard()


def _provenance(cfg: CampaignConfig, plan: Plan, version: str) -> dict:
    s = cfg.success
    ci = {"random": "Wilson score interval (95 %)",
          "sobol": f"Student t over {cfg.replicates} independent scrambled-Sobol replicates (95 %)",
          "lhs": "Wilson score interval (95 %), approximate for a Latin hypercube"}[cfg.sampler]
    return {
        "title": f"penrisk campaign {cfg.name}",
        "campaign": cfg.name, "description": cfg.description,
        "config_text": cfg.text, "config_hash": cfg.hash, "config_path": str(cfg.path),
        "seed": cfg.seed, "samples": cfg.samples, "sampler": cfg.sampler,
        "sampler_note": ("row i depends only on the seed and i" if cfg.sampler != "lhs" else
                         "Latin hypercube: every row depends on the sample count too"),
        "replicates": cfg.replicates if cfg.sampler == "sobol" else 0,
        "confidence_interval": ci, "penrisk_version": version,
        "success_depth_min_m": s.depth_min_m, "success_depth_max_m": s.depth_max_m,
        "success_payload_max_g": s.payload_max_g, "success_no_bottoming": int(s.no_bottoming),
        **({"success_tilt_max_deg": s.tilt_max_deg} if s.tilt_max_deg is not None else {}),
        "terrains": json.dumps({n: {"soils": t.soil_weights, "rock_abundance": t.rock_abundance,
                                    "description": t.description,
                                    **({"ice_table_depth_m": t.ice_table_depth.describe(),
                                        "ice_soil": t.ice_soil.name}
                                       if t.ice_table_depth is not None else {})}
                                for n, t in cfg.terrains.items()}),
        "designs": json.dumps(cfg.designs),
        "soil_classes": json.dumps({n: {"base": sc.base.name, "sampled": sc.sampled,
                                        "prior": sc.prior_source,
                                        **({"layers": [
                                            {"preset": lay.base.name,
                                             "thickness_m": lay.thickness.describe(),
                                             **{f: d.describe() for f, d in lay.dists.items()}}
                                            for lay in sc.layers]} if sc.layers else {})}
                                    for n, sc in cfg.soils.items()}),
        "model": cfg.model.name,
        "model_description": json.dumps({
            **cfg.model.describe(),
            "distributions": {k: d.describe() for k, d in cfg.model_dists.items()},
            "per_soil_class": {n: {**{k: d.describe() for k, d in sc.effect_dists.items()},
                                   **{p: f"prior {sc.prior_source}" for p in sc.prior_params
                                      if "." in p}}
                               for n, sc in cfg.soils.items()},
            "command_line": cfg.overrides}),
        "depends_on": json.dumps([{"path": p, "sha256": h} for p, h in cfg.depends]),
        "failure_modes": " ".join(FAILURE_MODES),
        "rock_min_diameter_m": cfg.rock_min_diameter_m,
        # How the impacts were integrated: the tolerances asked for (0: a fixed step)
        "solver": cfg.solver.describe(),
        "solver_depth_tol_m": cfg.solver.depth_tol,
        "solver_peak_rel_tol": cfg.solver.peak_tol,
        "solver_dt_s": cfg.solver.step_s if not cfg.solver.adaptive else 0.0,
        # Conventions, source and history, as every penrisk file carries them
        **dataset_attrs(f"penrisk campaign {cfg.name}", f"penrisk {version} run",
                        extra={"title": f"penrisk campaign {cfg.name}"}),
    }
