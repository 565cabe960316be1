"""Forward selection: diagnose, add the best significant effect, diagnose again, until nothing
more is significant.

>>> from penrisk.calibration.forward import forward_selection
>>> f = forward_selection(read_drop_tests(path), cv=3)
>>> [p["added"] for p in f.path]          # [None, "nose_ogive", "depth_hardening"]
>>> print(f.verdict)
>>> f.model                                # the selected model, with its fitted values

Each step is a whole :func:`~penrisk.calibration.diagnose.diagnose` from the model the
previous step chose: its base calibration is the winning candidate's calibration (not
recomputed), and its candidates are the ones not yet added.  The selection stops when no
candidate is significant by diagnose's own rule (a cross-validated gain of at least
:data:`~penrisk.calibration.diagnose.SIGNIFICANT_IMPROVEMENT` and more than
:data:`~penrisk.calibration.diagnose.SIGNIFICANT_SE` standard errors of the paired per-test
difference), or when none is left.  Cross-validated, so an extra parameter is added only
where it predicts held-out tests better, not merely fits them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from penrisk.calibration.diagnose import DiagnoseResult, diagnose
from penrisk.calibration.fit import CalibrationResult
from penrisk.io.files import json_safe


def path_entry(added: str | None, res: CalibrationResult) -> dict:
    """One step of the path: what was added, the model, and its errors."""
    return {"added": added, "effects": res.effects, "model": res.model_name,
            "values": dict(zip(res.model.param_names, res.model.theta)),
            "score": res.score, "score_cv": res.score_cv, "rmse": dict(res.rmse),
            "rmse_cv": dict(res.rmse_cv)}


@dataclass
class ForwardResult:
    """The steps of a forward selection and the story they tell.

    Attributes
    ----------
    steps : one :class:`DiagnoseResult` per model tried as base, first the starting model
    path : list of dict
        per model on the way,
        ``{"added", "effects", "score_cv", "score", "rmse", "rmse_cv", "values"}``; the
        first entry is the starting model (``added`` None)
    verdict : the story in one paragraph
    runtime_s : wall time [s]
    """

    steps: list[DiagnoseResult]
    path: list[dict]
    verdict: str
    runtime_s: float

    @property
    def final(self) -> DiagnoseResult:
        """The diagnosis of the selected model: what is still missing from it."""
        return self.steps[-1]

    @property
    def model(self):
        """The selected model, with its fitted effect parameter values."""
        return self.final.baseline.model

    @property
    def calibrations(self) -> list[CalibrationResult]:
        """The calibrated model of every step, from the start to the selected one."""
        return [s.baseline for s in self.steps]

    def to_json_dict(self) -> dict:
        """The selected model's diagnosis, plus ``"path"``, ``"steps"`` and the story."""
        out = self.final.to_json_dict()
        out.update({"path": self.path, "verdict": self.verdict, "forward": True,
                    "final_step_verdict": self.final.verdict,
                    "steps": [{"base": p["model"], "candidates": [c.to_json_dict(full=False)
                                                                  for c in s.candidates],
                               "verdict": s.verdict} for p, s in zip(self.path, self.steps)],
                    "runtime_s": self.runtime_s})
        return json_safe(out)

    def table(self) -> str:
        lines = ["forward selection (each step diagnosed from the model the step before chose):",
                 f"  {'step':<5} {'added':<18} {'score':>8} {'cross-val':>10}  {'change':>8}  model"]
        prev = None
        for k, p in enumerate(self.path):
            change = "" if prev is None or not math.isfinite(prev) else \
                f"{p['score_cv'] / prev - 1:+.0%}"
            lines.append(f"  {k:<5} {p['added'] or '(start)':<18} {p['score']:8.3g} "
                         f"{p['score_cv']:10.3g}  {change:>8}  {p['model']}")
            prev = p["score_cv"]
        lines += ["", f"diagnosis of the selected model ({self.final.baseline.model_name}):", "",
                  self.final.table(), "", "the path: " + self.verdict]
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.table()


def _story(path: list[dict], last: DiagnoseResult) -> str:
    start = path[0]
    text = (f"Starting from {'the baseline' if not start['effects'] else 'the model ' + start['model']}"
            f" (cross-validated score {start['score_cv']:.3g})")
    steps = []
    for prev, p in zip(path, path[1:]):
        depth = (f", depth RMSE {prev['rmse']['depth_m']:.3g} -> {p['rmse']['depth_m']:.3g} m"
                 if "depth_m" in p["rmse"] and "depth_m" in prev["rmse"] else "")
        steps.append(f"adding {p['added']} lowered it to {p['score_cv']:.3g} "
                     f"({p['score_cv'] / prev['score_cv'] - 1:+.0%}{depth})")
    if steps:
        text += ", " + ", then ".join(steps)
    else:
        text += ", no candidate is significant, so nothing was added"
    best = last.best
    if best is not None and not best.significant:
        text += (f"; nothing more is significant (the best remaining, {best.effect}, changes "
                 f"it by {-best.improvement:+.1%})")
    elif best is None:
        text += "; no candidate is left to try"
    from penrisk.calibration.diagnose import FIT_AT_NOISE
    fin = path[-1]["score_cv"]
    chosen = "the baseline" if not path[-1]["effects"] else path[-1]["model"]
    if math.isfinite(fin):
        text += (f". The selected model, {chosen}, fits at the noise level"
                 if fin <= FIT_AT_NOISE else
                 f". The selected model, {chosen}, still misses the data by "
                 f"{fin:.3g} times their noise: something the candidates do not describe is "
                 "missing (see the residual force of the last step)")
    return text + "."


def forward_selection(ds, extra_effects: Sequence = (), cv="loo", dt_s: float | None = None, *,
                      base=None, library=True, max_steps: int = 6, start=None,
                      progress: Callable[[str], None] | None = None,
                      **diagnose_kw) -> ForwardResult:
    """Diagnose from ``base``, add the best significant candidate, and repeat.

    Parameters
    ----------
    ds : a campaign dataset or directory
    extra_effects, cv, dt_s, library : as :func:`~penrisk.calibration.diagnose.diagnose`
    base : the starting model (default the baseline)
    max_steps : the most effects added
    start : start values of the first calibration (``{param: value}``)
    progress : called with a line of text as each calibration finishes
    """
    import xarray as xr

    from penrisk.measurements import read_drop_tests
    t0 = time.perf_counter()
    ds = ds if isinstance(ds, xr.Dataset) else read_drop_tests(ds)
    say = progress or (lambda s: None)
    step = diagnose(ds, extra_effects, cv=cv, dt_s=dt_s, base=base, library=library,
                    start=start, progress=progress, **diagnose_kw)
    steps, path = [step], [path_entry(None, step.baseline)]
    while len(steps) <= max_steps:
        best = step.best
        if best is None or not best.significant:
            break
        say(f"step {len(steps)}: adding {best.effect} (cross-validated score "
            f"{step.baseline.score_cv:.3g} -> {best.score_cv:.3g})")
        step = diagnose(ds, extra_effects, cv=cv, dt_s=dt_s, base=best.result.model,
                        base_result=best.result, library=library, progress=progress,
                        **diagnose_kw)
        steps.append(step)
        path.append(path_entry(best.effect, step.baseline))
    return ForwardResult(steps=steps, path=path, verdict=_story(path, step),
                         runtime_s=time.perf_counter() - t0)


__all__ = ["ForwardResult", "forward_selection", "path_entry"]
