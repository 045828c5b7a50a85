"""Samples -> outputs, through an :class:`~susp_ros.optim.engine.Engine`, with a resumable checkpoint.

A *model* maps numeric samples ``X`` (N, d) (:meth:`~susp_ros.studies.space.FactorSpace.transform`) to
outputs ``Y`` (N, n_out) and one error per sample (None: it ran); failed samples have NaN outputs.
:class:`CarModel` is the car: each sample through :func:`~susp_ros.studies.space.apply`, then the batch
evaluator (``method="time"``: :func:`~susp_ros.core.evaluate.evaluate`) or the frequency domain
(``"spectral"``: :func:`~susp_ros.core.spectral_comfort.spectral_metrics`), samples that share an episode
(every factor but the design's equal) in one vectorised call.  The analytic models of
:mod:`~susp_ros.studies.functions` are models too, so the sensitivity machinery is tested through the same
code and engine as the car.

:func:`run_samples` cuts the samples into work items (batches, those that share an episode side by side),
maps :func:`evaluate_item` over them with the model as the engine's ``shared`` argument (it crosses the
network once), and appends each finished item to a checkpoint file (one JSON line, flushed and synced);
a resumed run skips the items the checkpoint holds.  A result depends only on its item, so a resumed or
distributed run gives the numbers of an uninterrupted one.
"""
from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError, ParameterError, SuspError
from ..optim.engine import Engine, LocalEngine
from .space import FactorSpace, apply, check_factors, sample_design

__all__ = ["CarModel", "CAR_OUTPUTS", "SPECTRAL_METHODS", "evaluate_item", "make_items", "run_samples",
           "Checkpoint", "fingerprint"]

#: what the car model reports per sample: seat a_w (m/s^2), the largest travel of the four corners (m),
#: the largest tyre load ratio (-), the penalised objective, g1..g17
CAR_OUTPUTS: tuple[str, ...] = ("seat_wrms", "travel_max", "tyre_load_ratio_max", "objective",
                                *(f"g{i}" for i in range(1, 18)))
#: the car model's methods
SPECTRAL_METHODS: tuple[str, ...] = ("time", "spectral")


@dataclass(frozen=True)
class CarModel:
    """The car as a model of the study: samples -> :data:`CAR_OUTPUTS`.

    Attributes
    ----------
    space : the factors (the columns of a sample)
    base_flat : the base episode as the parameter table's names (:func:`~susp_ros.studies.space.config_from_flat`)
    base_design : the design the ``design.*`` factors change
    method : "time" (simulated episode; travel and tyre load are maxima) or "spectral" (ISO 8608 road,
        frequency domain; travel and tyre load are :data:`~susp_ros.core.spectral_comfort.PEAK_FACTOR` sigma
        values, as its constraints take them; g11..g14, g16 do not apply and are NaN)
    time_method : the batch evaluator's engine (``evaluate(method=...)``), default "auto"
    """

    space: FactorSpace
    base_flat: Mapping[str, Any]
    base_design: Any
    method: str = "time"
    time_method: str = "auto"
    outputs: tuple[str, ...] = field(default=CAR_OUTPUTS)

    def __post_init__(self) -> None:
        if self.method not in SPECTRAL_METHODS:
            raise ParameterError(f"method must be time or spectral, got {self.method!r}")
        object.__setattr__(self, "base_flat", dict(self.base_flat))
        check_factors(self.space, self.base_flat)

    def group_keys(self, X: np.ndarray) -> list[tuple[Any, ...]]:
        """Per sample, what its episode depends on (every factor but the design's)."""
        cols = [j for j, n in enumerate(self.space.names) if not n.startswith("design.")]
        return [tuple(float(v) for v in row[cols]) for row in np.asarray(X, dtype=float)]

    def __call__(self, X: np.ndarray) -> tuple[np.ndarray, list[str | None]]:
        X = np.asarray(X, dtype=float)
        Y = np.full((X.shape[0], len(self.outputs)), np.nan)
        errors: list[str | None] = [None] * X.shape[0]
        groups: dict[tuple[Any, ...], list[int]] = {}
        for i, k in enumerate(self.group_keys(X)):
            groups.setdefault(k, []).append(i)
        for rows in groups.values():
            designs, ok, cfg = [], [], None
            for i in rows:
                values = self.space.values(X[i])
                try:  # the group's episode once (its samples differ only in the design), each sample's design
                    if cfg is None:
                        d, cfg = apply(self.base_flat, self.base_design, values)
                    else:
                        d = sample_design(self.base_design, values)
                except SuspError as exc:  # this sample's values: it fails, the others run
                    errors[i] = str(exc)
                    continue
                designs.append(d)
                ok.append(i)
            if not ok:
                continue
            try:
                y, err = self._evaluate(designs, cfg)
            except SuspError as exc:  # the episode of the group cannot run
                for i in ok:
                    errors[i] = str(exc)
                continue
            Y[ok] = y
            for i, e in zip(ok, err, strict=True):
                errors[i] = e
        return Y, errors

    def _evaluate(self, designs: list[Any], cfg: Any) -> tuple[np.ndarray, list[str | None]]:
        if self.method == "spectral":
            return self._spectral(designs, cfg)
        from ..core.evaluate import evaluate

        res = evaluate(designs, cfg, method=self.time_method)
        m = res.metrics
        y = np.column_stack([m["seat_wrms"], np.max(m["travel_max"], axis=1), np.max(m["tyre_load_ratio_max"], axis=1),
                             m["objective"], m["g"]])
        err = list(res.errors)
        y[[e is not None for e in err]] = np.nan  # a failed episode has no metric (as susp eval reports it)
        return y, err

    def _spectral(self, designs: list[Any], cfg: Any) -> tuple[np.ndarray, list[str | None]]:
        from ..core.plan import EpisodePlan
        from ..core.road import ISO8608Road
        from ..core.spectral_comfort import PEAK_FACTOR, spectral_metrics

        if not isinstance(cfg.road, ISO8608Road):
            raise ConfigError(f"--method spectral needs an ISO 8608 road (road.type: iso8608); the study's road is "
                              f"{type(cfg.road).__name__}")
        plan = EpisodePlan.from_config(cfg, designs)
        m = spectral_metrics(plan, cfg.road).metrics
        y = np.column_stack([m["seat_wrms"], PEAK_FACTOR * np.max(m["travel_rms"], axis=1),
                             PEAK_FACTOR * np.max(m["tyre_load_ratio_rms"], axis=1), m["objective"], m["g"]])
        err: list[str | None] = [None if bool(s) else "closed loop not asymptotically stable" for s in m["stable"]]
        for p, e in enumerate(plan.lqr_errors):
            err[p] = e if e is not None else err[p]
        y[[e is not None for e in err]] = np.nan
        return y, err


def evaluate_item(item: tuple[list[int], np.ndarray], model: Callable[[np.ndarray], Any]) -> dict[str, Any]:
    """One work item (sample indices, their numeric samples) through ``model``: the engine's function."""
    idx, X = item
    Y, errors = model(X)
    return {"indices": list(idx), "Y": np.asarray(Y, dtype=float).tolist(), "errors": list(errors)}


def make_items(X: np.ndarray, model: Any, batch: int) -> list[tuple[list[int], np.ndarray]]:
    """Work items of at most ``batch`` samples, those that share an episode side by side (stable order)."""
    if isinstance(batch, bool) or not isinstance(batch, int | np.integer) or batch < 1:
        raise ParameterError(f"batch must be an integer >= 1, got {batch!r}")
    n = X.shape[0]
    order = list(range(n))
    if hasattr(model, "group_keys"):
        keys = model.group_keys(X)
        first: dict[Any, int] = {}
        for i, k in enumerate(keys):
            first.setdefault(k, i)
        order.sort(key=lambda i: first[keys[i]])  # groups in order of first appearance, samples in order
    return [(order[s:s + batch], X[order[s:s + batch]]) for s in range(0, n, batch)]


def fingerprint(obj: Any) -> str:
    """A short hash of a JSON-ready description of a study (what its checkpoint must belong to)."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


class Checkpoint:
    """The finished work items of a study, one JSON line each after a header line (the study's fingerprint).

    Each line is written, flushed and synced as its item finishes, so a killed run loses at most the item
    being written (a torn last line is ignored on resume).
    """

    def __init__(self, path: str | Path, study: str, *, resume: bool) -> None:
        self.path = Path(path)
        self.study = study
        self.done: dict[int, dict[str, Any]] = {}
        if resume and self.path.exists():
            self._read()
            self._fh = self.path.open("a", encoding="utf-8")
        else:
            if resume:
                raise ConfigError(f"{self.path}: no checkpoint to resume")
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = self.path.open("w", encoding="utf-8")
            self._write({"study": study})

    def _read(self) -> None:
        lines = self.path.read_text(encoding="utf-8").splitlines()
        try:
            head = json.loads(lines[0]) if lines else {}
        except json.JSONDecodeError:
            head = {}
        if head.get("study") != self.study:
            raise ConfigError(f"{self.path}: the checkpoint is of another study (other factors, samples, seed, "
                              "method or episode); start it again without --resume or use another --out")
        good = 1
        for n, line in enumerate(lines[1:], start=1):
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                break  # a line torn by a kill: that item runs again
            self.done[int(rec["item"])] = rec
            good = n + 1
        if good < len(lines):  # drop the torn tail so that appended lines start on a line of their own
            with self.path.open("w", encoding="utf-8") as fh:
                fh.write("".join(x + "\n" for x in lines[:good]))

    def _write(self, rec: Mapping[str, Any]) -> None:
        self._fh.write(json.dumps(rec) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def add(self, item: int, result: Mapping[str, Any]) -> None:
        rec = {"item": int(item), **result}
        self.done[int(item)] = rec
        self._write(rec)

    def close(self) -> None:
        self._fh.close()


def run_samples(model: Callable[[np.ndarray], Any], X: np.ndarray, *, engine: Engine | None = None,
                batch: int = 256, checkpoint: Checkpoint | None = None,
                progress: Callable[[int], None] | None = None) -> tuple[np.ndarray, list[str | None]]:
    """Every sample of ``X`` through ``model`` on ``engine`` (default: this process).

    Returns ``Y`` (N, n_out) and the errors (None per sample that ran), in the order of ``X``;
    ``progress(n)`` is called with the samples of each finished item (those of the checkpoint first).
    """
    X = np.asarray(X, dtype=float)
    engine = engine or LocalEngine()
    items = make_items(X, model, batch)
    results: dict[int, Mapping[str, Any]] = {}
    if checkpoint is not None:
        for k, rec in checkpoint.done.items():
            if 0 <= k < len(items) and list(rec["indices"]) == list(items[k][0]):
                results[k] = rec
        if progress is not None and results:
            progress(sum(len(r["indices"]) for r in results.values()))
    todo = [k for k in range(len(items)) if k not in results]
    for j, res in engine.map_unordered(evaluate_item, [items[k] for k in todo], model):
        k = todo[j]
        results[k] = res
        if checkpoint is not None:
            checkpoint.add(k, res)
        if progress is not None:
            progress(len(res["indices"]))
    n_out = len(getattr(model, "outputs", ())) or len(next(iter(results.values()))["Y"][0])
    Y = np.full((X.shape[0], n_out), np.nan)
    errors: list[str | None] = [None] * X.shape[0]
    for res in results.values():
        idx = list(res["indices"])
        Y[idx] = np.asarray(res["Y"], dtype=float).reshape(len(idx), n_out)
        for i, e in zip(idx, res["errors"], strict=True):
            errors[i] = e
    return Y, errors

