"""Running a campaign: chunks on disk as they finish, resume, dask, one atomic result file.

While a campaign runs, each finished chunk is written (atomically) into
``RESULT.nc.partial/`` beside the result, with a manifest of what is being run.  When
every chunk is there, they are streamed into ``RESULT.nc`` (netCDF4 through h5netcdf,
written by this process only), which appears by an atomic rename; then the partial
directory goes.  Killing the run at any moment therefore loses at most the chunks in
flight, and ``--resume`` continues from the chunks on disk.  Because every row depends
only on the config, the seed and its index, the result's data variables equal an
uninterrupted run's exactly, whatever the chunking, thread count or cluster.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import pickle
import shutil
import sys
from pathlib import Path

import numpy as np

from penrisk.campaign.config import CampaignConfig
from penrisk.campaign.engine import FAILURE_MODES, Plan, compute_chunk, variable_attrs
from penrisk.errors import InputError

_BOOL = ("rock_hit", "bottomed", "timed_out", "diverged", "success")
_PLANS: dict[str, Plan] = {}


class ResumeError(InputError):
    """A run cannot start or resume as asked; the message says why and what to do."""


def partial_dir(out_path: Path) -> Path:
    return out_path.with_name(out_path.name + ".partial")


def _manifest(cfg: CampaignConfig) -> dict:
    from penrisk import __version__
    return {"config_hash": cfg.hash, "config_path": str(cfg.path), "seed": cfg.seed,
            "samples": cfg.samples, "sampler": cfg.sampler, "chunk_size": cfg.chunk_size,
            "penrisk_version": __version__,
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
                 until_halfwidth: float | None = None, max_samples: int | None = None) -> Path:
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
    """
    out_path = Path(out_path)
    if until_halfwidth is not None and cfg.sampler == "lhs":
        raise ResumeError("--until-halfwidth needs the random or sobol sampler: a Latin hypercube "
                          "cannot grow without changing every row")
    if not out_path.resolve().parent.is_dir():
        raise ResumeError(f"cannot write {out_path}: directory {out_path.resolve().parent} does not exist")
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
    # Connect before anything lands on disk: a bad cluster address leaves nothing behind.
    client, cluster = _connect(dask) if dask else (None, None)
    try:
        part.mkdir(exist_ok=True)
        _write_manifest(part, cfg)
        while True:
            _run_chunks(cfg, part, client, progress)
            if until_halfwidth is None:
                break
            width = _max_halfwidth(cfg, part)
            limit = max_samples or 100 * cfg.samples
            if width <= until_halfwidth or cfg.samples >= limit:
                if width > until_halfwidth:
                    print(f"stopped at {cfg.samples} samples (max): half-width {width:.4f} > "
                          f"{until_halfwidth}", file=sys.stderr)
                break
            grown = min(limit, 2 * cfg.samples)
            grown = int(math.ceil(grown / cfg.chunk_size) * cfg.chunk_size) if grown < limit else limit
            if progress:
                print(f"half-width {width:.4f} > {until_halfwidth}: growing to {grown} samples",
                      file=sys.stderr)
            cfg = cfg.with_overrides(samples=grown)
            _write_manifest(part, cfg)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    _assemble(cfg, part, out_path)
    shutil.rmtree(part)
    return out_path


def _chunks(cfg: CampaignConfig):
    for k, i0 in enumerate(range(0, cfg.samples, cfg.chunk_size)):
        yield k, i0, min(cfg.samples, i0 + cfg.chunk_size)


def _chunk_file(part: Path, k: int, i0: int, i1: int) -> Path:
    return part / f"chunk_{k:06d}_{i0}_{i1}.npz"


def _run_chunks(cfg, part, client, progress):
    todo = [(k, i0, i1) for k, i0, i1 in _chunks(cfg) if not _chunk_file(part, k, i0, i1).exists()]
    done = cfg.samples - sum(i1 - i0 for _, i0, i1 in todo)
    if not todo:
        return
    if progress:
        from tqdm.auto import tqdm
    else:  # tqdm.auto warns in a notebook without ipywidgets, even for a hidden bar
        from tqdm import tqdm
    bar = tqdm(total=cfg.samples, initial=done, unit="impact", desc=cfg.name,
               disable=not progress, smoothing=0.1, dynamic_ncols=True)
    try:
        if client is None:
            plan = _plan(cfg)
            for k, i0, i1 in todo:
                _save_chunk(_chunk_file(part, k, i0, i1), compute_chunk(cfg, i0, i1, plan=plan))
                bar.update(i1 - i0)
        else:
            from distributed import as_completed
            futures = {client.submit(chunk_task, cfg, i0, i1, pure=False): (k, i0, i1)
                       for k, i0, i1 in todo}
            for fut in as_completed(futures):
                k, i0, i1 = futures[fut]
                _save_chunk(_chunk_file(part, k, i0, i1), fut.result())  # written here, by the client
                bar.update(i1 - i0)
                del fut
    finally:
        bar.close()


def _save_chunk(path: Path, arrays: dict) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
    os.replace(tmp, path)


def _load_chunks(cfg, part):
    for k, i0, i1 in _chunks(cfg):
        with np.load(_chunk_file(part, k, i0, i1)) as z:
            yield i0, i1, {name: z[name] for name in z.files}


def _write_manifest(part: Path, cfg: CampaignConfig) -> None:
    tmp = part / ".manifest.json.tmp"
    tmp.write_text(json.dumps(_manifest(cfg), indent=2))
    os.replace(tmp, part / "manifest.json")


def _check_manifest(cfg: CampaignConfig, part: Path, growing: bool) -> None:
    try:
        old = json.loads((part / "manifest.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        raise ResumeError(f"{part} has no readable manifest.json; delete it to start afresh") from None
    new = _manifest(cfg)
    # The penrisk version too: chunks of another version may hold other numbers.
    changed = [k for k in ("config_hash", "seed", "samples", "sampler", "chunk_size",
                           "penrisk_version")
               if old.get(k) != new[k] and not (growing and k == "samples")]
    if changed:
        details = ", ".join(f"{k} ({old.get(k)} -> {new[k]})" if k != "config_hash"
                            else _what_changed(old, new) for k in changed)
        raise ResumeError(f"cannot resume {part}: {details} changed since the interrupted run; "
                          "run with the same config, seed and --samples, or delete the directory")


def _check_finished(cfg: CampaignConfig, out_path: Path) -> None:
    import h5netcdf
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


def _connect(address: str):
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
    return Client(address), None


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


def _assemble(cfg: CampaignConfig, part: Path, out_path: Path) -> None:
    """Stream the chunks into one netCDF file, then rename it into place."""
    import h5netcdf

    from penrisk import __version__

    plan = _plan(cfg)
    attrs = variable_attrs(plan)
    tmp = out_path.with_name(f".{out_path.name}.{os.getpid()}.tmp")
    try:
        with h5netcdf.File(tmp, "w") as f:
            f.dimensions = {"sample": cfg.samples}
            chunk = min(cfg.samples, 65536)
            variables = {}
            for i0, i1, arrays in _load_chunks(cfg, part):
                for name, a in arrays.items():
                    if name == "sample":
                        dtype = np.int64
                    elif name in _BOOL:
                        dtype = np.int8
                    else:
                        dtype = a.dtype
                    if name not in variables:
                        v = f.create_variable(name, ("sample",), dtype, chunks=(chunk,),
                                              compression="gzip", compression_opts=1)
                        for k, val in attrs.get(name, {"units": "1", "long_name": name}).items():
                            v.attrs[k] = val
                        variables[name] = v
                    variables[name][i0:i1] = a.astype(dtype)
            f.attrs.update(_provenance(cfg, plan, __version__))
        os.replace(tmp, out_path)
    finally:
        if tmp.exists():
            tmp.unlink()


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
        "terrains": json.dumps({n: {"soils": t.soil_weights, "rock_abundance": t.rock_abundance,
                                    "description": t.description} for n, t in cfg.terrains.items()}),
        "designs": json.dumps(cfg.designs),
        "soil_classes": json.dumps({n: {"base": sc.base.name, "sampled": sc.sampled,
                                        "prior": sc.prior_source} for n, sc in cfg.soils.items()}),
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
        "Conventions": "CF-1.8",
    }
