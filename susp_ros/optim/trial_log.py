"""JSON-lines trial log: every evaluated candidate, flushed as each batch completes.

Format (``susp_ros.trial_log`` version 1), one JSON object per line:

* line 1, the header::

    {"format": "susp_ros.trial_log", "version": 1, "method": "ga", "seed": 1,
     "budget": 2000, "pop_size": 40, "options": {...}, "space": {"names": [...],
     "lower": [...], "upper": [...]}, "meta": {"mode": "passive", ...},
     "created": "2025-...Z"}

* then one line per evaluated trial, in evaluation order::

    {"index": 0, "batch": 0, "x": [...], "result": {<the EvaluateFn's dict: design,
     metrics, g, objective, feasible, ...>}}

Floats are written with Python's shortest round-trip repr, so a logged ``x``
reads back bit for bit; a diverged design's non-finite metrics are written
as the ``NaN`` / ``Infinity`` tokens of Python's :mod:`json`.

Each batch is written with one ``write``, then ``flush`` and ``os.fsync``.  A
kill can therefore leave at most one incomplete line, the last one, with no
terminating newline: :func:`read_trial_log` drops it (and :class:`TrialLog`
cuts it off before appending).  Any other unreadable line is corruption.

Resuming (``TrialLog(path, resume=True)``) reads and validates the whole file
before anything is written: the header must match the run (format, version,
method, seed, budget, pop size, options, space and the caller's ``meta``) and
every trial line must be well-formed with consecutive indices.  The runner
then replays the algorithm, answering each requested candidate from the log
while the logged ``x`` equals the requested one; the first new evaluation is
the first write.
"""
from __future__ import annotations

import datetime as _dt
import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np

from ..errors import TrialLogError

__all__ = ["TRIAL_LOG_FORMAT", "TRIAL_LOG_VERSION", "Trial", "TrialLog", "read_trial_log", "HEADER_KEYS"]

TRIAL_LOG_FORMAT = "susp_ros.trial_log"
TRIAL_LOG_VERSION = 1
#: header fields that must equal the run's for a resume
HEADER_KEYS: tuple[str, ...] = ("method", "seed", "budget", "pop_size", "options", "space", "meta")


@dataclass(frozen=True)
class Trial:
    """One logged evaluation.

    Attributes
    ----------
    index : int, position in evaluation order (0-based)
    batch : int, batch (EvaluateFn call) it belonged to
    x : (n_var,) candidate in the space's order
    result : dict returned by the EvaluateFn
    line : int, 1-based line number in the file
    """

    index: int
    batch: int
    x: np.ndarray
    result: dict[str, Any]
    line: int


def _default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.bool_):
        return bool(o)
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, Mapping):
        return dict(o)
    if isinstance(o, tuple | set | frozenset):
        return list(o)
    raise TypeError(f"object of type {type(o).__name__} is not JSON serialisable")


def _dumps(obj: Any) -> str:
    return json.dumps(obj, default=_default, separators=(",", ":"))


def _jsonable(obj: Any) -> Any:
    """Round-trip through JSON (normalises tuples, numpy scalars)."""
    return json.loads(_dumps(obj))


def _describe(v: Any) -> str:
    s = json.dumps(v, default=_default, sort_keys=True)
    return s if len(s) <= 200 else s[:197] + "..."


def read_trial_log(path: str | Path) -> tuple[dict[str, Any], list[Trial], bool]:
    """Read and validate a trial log.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    header : dict
    trials : list of Trial, in index order
    truncated : bool
        True if an incomplete last line (no newline, unreadable) was dropped.

    Raises
    ------
    TrialLogError
        Missing or unreadable file; first line not a ``susp_ros.trial_log``
        header of a supported version; a trial line that is not JSON (other
        than an incomplete last line), not a well-formed trial, or out of order.
    """
    header, trials, truncated, _ = _read(Path(path))
    return header, trials, truncated


def _read(p: Path, check: Callable[[dict[str, Any]], None] | None = None,
          ) -> tuple[dict[str, Any], list[Trial], bool, int]:
    """Also returns the byte length of the complete part of the file.

    ``check(header)`` runs after the header is read and before the trial lines
    are validated (so that a log of another run is reported as such).
    """
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise TrialLogError(f"trial log {str(p)!r} does not exist") from None
    except OSError as exc:
        raise TrialLogError(f"cannot read trial log {str(p)!r}: {exc.strerror or exc}") from None
    lines = data.split(b"\n")
    # data ends with "\n" -> the last piece is b"" (complete); otherwise it is an unterminated tail
    tail = lines.pop()
    complete_len = len(data) - len(tail)
    truncated = False
    if tail.strip():
        # incomplete write of the last line: dropped (if it happens to be complete JSON it is
        # still dropped, since its newline, written in the same write, is missing)
        truncated = True
    if not lines:
        if truncated:
            raise TrialLogError(f"trial log {str(p)!r}: line 1: the header is incomplete (an interrupted write); "
                                "not a usable trial log")
        raise TrialLogError(f"trial log {str(p)!r} is empty: not a trial log")

    header = _load_line(p, 1, lines[0])
    _check_header(p, header)
    if check is not None:
        check(header)
    space = header["space"]
    try:
        n_var = len(space["names"])
    except (TypeError, KeyError):
        raise TrialLogError(f"trial log {str(p)!r}: line 1: header 'space' has no 'names'") from None
    trials: list[Trial] = []
    for i, raw in enumerate(lines[1:], start=2):
        trials.append(_parse_trial(p, i, raw, len(trials), n_var))
    return header, trials, truncated, complete_len


def _load_line(p: Path, i: int, raw: bytes) -> Any:
    """Line ``i`` of trial log ``p`` as JSON."""
    try:
        return json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        what = "is not JSON" if i > 1 else "is not JSON, so this is not a susp_ros trial log"
        raise TrialLogError(f"trial log {str(p)!r}: line {i} {what} ({exc})") from None


def _check_header(p: Path, header: Any) -> None:
    """Line 1 of trial log ``p``: a header of this format and version with every key."""
    if not isinstance(header, dict) or header.get("format") != TRIAL_LOG_FORMAT:
        fmt = header.get("format") if isinstance(header, dict) else None
        raise TrialLogError(f"trial log {str(p)!r}: line 1 is not a {TRIAL_LOG_FORMAT} header "
                            f"(format {fmt!r}): a foreign file")
    if header.get("version") != TRIAL_LOG_VERSION:
        raise TrialLogError(f"trial log {str(p)!r}: line 1: unsupported version {header.get('version')!r} "
                            f"(this program reads version {TRIAL_LOG_VERSION})")
    missing = [k for k in HEADER_KEYS if k not in header]
    if missing:
        raise TrialLogError(f"trial log {str(p)!r}: line 1: header lacks {', '.join(map(repr, missing))}")


def _parse_trial(p: Path, i: int, raw: bytes, index: int, n_var: int) -> Trial:
    """Line ``i`` of trial log ``p``: the trial numbered ``index`` of a space of ``n_var`` variables."""
    if not raw.strip():
        raise TrialLogError(f"trial log {str(p)!r}: line {i} is empty (corrupt log)")
    rec = _load_line(p, i, raw)
    if not isinstance(rec, dict) or not {"index", "x", "result"} <= set(rec):
        raise TrialLogError(f"trial log {str(p)!r}: line {i} is not a trial record "
                            "(needs 'index', 'x' and 'result')")
    idx = rec["index"]
    if not isinstance(idx, int) or idx != index:
        raise TrialLogError(f"trial log {str(p)!r}: line {i}: trial index {idx!r}, expected {index} "
                            "(trials out of order or missing)")
    x = rec["x"]
    if (not isinstance(x, list) or len(x) != n_var
            or not all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in x)):
        raise TrialLogError(f"trial log {str(p)!r}: line {i}: 'x' must be {n_var} finite numbers")
    res = rec["result"]
    obj = res.get("objective") if isinstance(res, dict) else None
    if not isinstance(obj, int | float) or isinstance(obj, bool):
        raise TrialLogError(f"trial log {str(p)!r}: line {i}: 'result' must be a mapping with a numeric "
                            "'objective'")
    batch = rec.get("batch", -1)
    return Trial(index=idx, batch=int(batch) if isinstance(batch, int) else -1,
                 x=np.array(x, dtype=float), result=res, line=i)


class TrialLog:
    """A trial log file, written (or resumed) by :func:`susp_ros.optim.runner.run`.

    Parameters
    ----------
    path : str or Path
    resume : bool
        Continue an existing log (it must exist and match the run).
    overwrite : bool
        For a new log, replace an existing file (otherwise an existing file is an error).
    meta : mapping, optional
        Caller's description of the evaluation (mode, episode settings, ...),
        stored in the header and compared on resume.  JSON-ready values.
    fsync : bool
        ``os.fsync`` after every batch (default True).

    Raises
    ------
    TrialLogError
        From :meth:`open`: see there.
    """

    def __init__(self, path: str | Path, *, resume: bool = False, overwrite: bool = False,
                 meta: Mapping[str, Any] | None = None, fsync: bool = True) -> None:
        self.path = Path(path)
        self.resume = bool(resume)
        self.overwrite = bool(overwrite)
        try:
            self.meta: dict[str, Any] = _jsonable(dict(meta or {}))
        except (TypeError, ValueError) as exc:
            raise TrialLogError(f"trial log {str(self.path)!r}: meta is not JSON-serialisable: {exc}") from None
        self.fsync = bool(fsync)
        self.header: dict[str, Any] | None = None
        self.n_written = 0
        self._f: IO[bytes] | None = None
        self._complete_len: int | None = None
        self._truncated = False
        self._opened = False

    # -- lifecycle ----------------------------------------------------------------------------
    def open(self, header: Mapping[str, Any]) -> list[Trial]:
        """Validate (resume) or create the log; return the logged trials (empty for a new log).

        ``header`` holds the run's :data:`HEADER_KEYS` except ``meta`` (taken from
        the constructor).  A new log gets its header written and synced here;
        a resumed log is only read.

        Raises
        ------
        TrialLogError
            New log: the file exists (without ``overwrite``) or cannot be created.
            Resume: the file is missing, corrupt, foreign, or its header differs
            from the run's (the message names the field).  The file is not modified.
        """
        if self._opened:
            raise TrialLogError(f"trial log {str(self.path)!r} is already open")
        full = {"format": TRIAL_LOG_FORMAT, "version": TRIAL_LOG_VERSION}
        full.update(_jsonable({k: v for k, v in header.items() if k != "meta"}))
        full["meta"] = self.meta
        if self.resume:
            def check(logged_header: dict[str, Any]) -> None:
                for k in HEADER_KEYS:
                    if logged_header.get(k) != full.get(k):
                        raise TrialLogError(
                            f"trial log {str(self.path)!r}: line 1: the log was written with {k} = "
                            f"{_describe(logged_header.get(k))} but this run has {k} = {_describe(full.get(k))}; "
                            "resume needs the same method, seed, budget, population, options, space and "
                            "evaluation (meta)")

            logged_header, trials, truncated, complete_len = _read(self.path, check)
            self.header = logged_header
            self._complete_len = complete_len
            self._truncated = truncated
            self.n_written = len(trials)
            self._opened = True
            return trials
        if self.path.exists() and not self.overwrite:
            raise TrialLogError(f"trial log {str(self.path)!r} already exists; resume it, choose another path "
                                "or allow overwriting")
        full["created"] = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
        try:
            self._f = open(self.path, "wb")  # noqa: SIM115 - closed in close()
            self._write([full])
        except OSError as exc:
            self.close()
            raise TrialLogError(f"cannot write trial log {str(self.path)!r}: {exc.strerror or exc}") from None
        self.header = full
        self.n_written = 0
        self._opened = True
        return []

    def _ensure_writer(self) -> IO[bytes]:
        if self._f is None:
            if not self._opened:
                raise TrialLogError(f"trial log {str(self.path)!r} is not open")
            try:
                f = open(self.path, "r+b")  # noqa: SIM115 - closed in close()
                if self._complete_len is not None:
                    f.truncate(self._complete_len)   # drop an incomplete last line
                f.seek(0, os.SEEK_END)
            except OSError as exc:
                raise TrialLogError(f"cannot append to trial log {str(self.path)!r}: {exc.strerror or exc}") from None
            self._f = f
        return self._f

    def _write(self, records: Sequence[Mapping[str, Any]]) -> None:
        assert self._f is not None
        self._f.write("".join(_dumps(r) + "\n" for r in records).encode("utf-8"))
        self._f.flush()
        if self.fsync:
            os.fsync(self._f.fileno())

    def append(self, batch: int, start: int, X: np.ndarray, results: Sequence[Mapping[str, Any]]) -> None:
        """Append trials ``start .. start+len(X)-1`` of batch ``batch``, flushed and synced.

        Raises
        ------
        TrialLogError
            The trials do not continue the log, or the file cannot be written.
        """
        if start != self.n_written:
            raise TrialLogError(f"trial log {str(self.path)!r}: appending trial {start} but the log holds "
                                f"{self.n_written} trials")
        self._ensure_writer()
        X = np.asarray(X, dtype=float)
        recs = [{"index": start + k, "batch": int(batch), "x": [float(v) for v in X[k]], "result": r}
                for k, r in enumerate(results)]
        try:
            self._write(recs)
        except (TypeError, ValueError) as exc:
            raise TrialLogError(f"trial log {str(self.path)!r}: a result is not JSON-serialisable: {exc}") from None
        except OSError as exc:
            raise TrialLogError(f"cannot append to trial log {str(self.path)!r}: {exc.strerror or exc}") from None
        self.n_written += len(recs)

    def close(self) -> None:
        """Close the file (idempotent)."""
        if self._f is not None:
            try:
                self._f.close()
            finally:
                self._f = None

    def __enter__(self) -> TrialLog:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    @property
    def dropped_incomplete_line(self) -> bool:
        """True if resuming found (and will cut off) an incomplete last line."""
        return self._truncated
