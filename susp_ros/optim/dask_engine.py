"""Dask as the engine beyond one machine: ``--dask local``, ``--dask local:N``, ``--dask tcp://HOST:PORT``.

:func:`dask_engine` returns an :class:`~susp_ros.optim.engine.Engine` (the module's contract) on

* ``local`` / ``local:N``: a :class:`distributed.LocalCluster` started here, of N single-threaded worker
  processes (default: this machine's cores), bound to 127.0.0.1, with no dashboard and no logs on
  stdout; it stops with the engine;
* ``tcp://HOST:PORT``: a :class:`distributed.Client` to a scheduler the user started with Dask's own
  commands (``dask scheduler``; ``dask worker tcp://HOST:PORT`` on each machine, with the same
  susp_ros installed: docs/distributed.md).

What Dask does and this module does not: splitting the items over the workers, retrying an item
whose function raised (``retries``), and rescheduling the items of a worker that was lost.  The
shared argument is scattered to the workers once (``broadcast=True``) and reused by every later map
with the same object; each item is one task (``pure=False``: two equal items are still two results),
and each index is yielded once.  No ROS here: a Dask worker imports only the core and ``optim/``.
"""
from __future__ import annotations

import logging
import os
import re
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from ..errors import ConfigError, EvaluationError

__all__ = ["DaskEngine", "dask_engine", "parse_spec", "CONNECT_TIMEOUT", "WORKER_TIMEOUT", "RETRIES"]

#: s to wait for the scheduler at a ``tcp://`` address to answer
CONNECT_TIMEOUT = 10.0
#: s to wait for the first worker to join the scheduler
WORKER_TIMEOUT = 60.0
#: extra attempts Dask makes of an item whose function raised (a lost worker's items are rescheduled anyway)
RETRIES = 1

_LOCAL = re.compile(r"^local(?::(\d+))?$")
_TCP = re.compile(r"^tcp://(\[[0-9a-fA-F:]+\]|[A-Za-z0-9_.-]+):(\d{1,5})$")
#: what every local worker process is given: one thread each (numba's too; the BLAS ones Dask sets already)
_WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
               "OPENBLAS_NUM_THREADS": "1"}


def parse_spec(spec: str) -> tuple[str, int | str]:
    """``"local"`` -> ("local", cores), ``"local:N"`` -> ("local", N), ``"tcp://H:P"`` -> ("tcp", the address).

    Raises
    ------
    ConfigError
        Anything else (the message shows the accepted forms).
    """
    s = str(spec).strip()
    m = _LOCAL.match(s)
    if m:
        n = int(m.group(1)) if m.group(1) else _cores()
        if n < 1:
            raise ConfigError(f"Dask engine {spec!r}: a local cluster needs at least 1 worker")
        return "local", n
    m = _TCP.match(s)
    if m and 0 < int(m.group(2)) < 65536:
        return "tcp", s
    raise ConfigError(f"Dask engine {spec!r}: expected 'local', 'local:N' (N workers) or tcp://HOST:PORT "
                      "(a scheduler started with 'dask scheduler')")


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class DaskEngine:
    """An :class:`~susp_ros.optim.engine.Engine` on a :class:`distributed.Client` (see the module docstring).

    Parameters
    ----------
    client : the connected client
    cluster : the local cluster the engine started and stops (None for a user's scheduler)
    name : one line for logs and benchmarks
    retries : Dask's ``retries`` of every item
    """

    def __init__(self, client: Any, cluster: Any = None, *, name: str, retries: int = RETRIES) -> None:
        self.client, self.cluster, self.name, self.retries = client, cluster, name, int(retries)
        #: the scheduler's address (``tcp://127.0.0.1:port`` for a local cluster)
        self.address = str(client.scheduler.address)
        self._shared: tuple[Any, Any] | None = None  # (object, its scattered future)

    @property
    def workers(self) -> int:
        """Threads of the workers now connected (items evaluated at once); at least 1."""
        return max(1, sum(self.client.nthreads().values()))

    def _scatter(self, shared: Any) -> Any:
        """The future of ``shared`` on the workers: scattered once, then reused while it is the same object."""
        if self._shared is not None and self._shared[0] is shared and self._shared[1].status == "finished":
            return self._shared[1]
        fut = self.client.scatter(shared, broadcast=True, hash=False)
        self._shared = (shared, fut)
        return fut

    def map_unordered(self, fn: Callable[..., Any], items: Sequence[Any],
                      shared: Any = None) -> Iterator[tuple[int, Any]]:
        """``(index, fn(items[index][, shared]))`` as the items finish on the cluster, each index once.

        Raises
        ------
        EvaluationError
            A worker cannot import susp_ros, or Dask gave an item up (its workers died too often);
            an exception of ``fn`` itself is re-raised as it was raised on the worker.
        """
        from distributed import as_completed

        n = len(items)
        if n == 0:
            return
        iterables: list[Any] = [list(items)]
        if shared is not None:
            iterables.append([self._scatter(shared)] * n)
        futures = self.client.map(fn, *iterables, pure=False, retries=self.retries)
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for fut, result in as_completed(futures, with_results=True):
                i = index.pop(fut.key, None)
                if i is not None:  # each index once, whatever Dask recomputed
                    yield i, result
        except ImportError as exc:
            raise _explained(exc, self.address) from exc
        except Exception as exc:
            if type(exc).__name__ == "KilledWorker":
                raise EvaluationError(f"Dask at {self.address} gave an item up: {exc}") from exc
            raise
        finally:
            if index:  # closed early or failed: nothing keeps running for nobody
                self.client.cancel([f for f in futures if f.key in index])

    def close(self) -> None:
        """Disconnect; stop the local cluster if the engine started it (idempotent)."""
        self._shared = None
        client, cluster, self.client, self.cluster = self.client, self.cluster, _Closed(), None
        if isinstance(client, _Closed):
            return
        client.close()
        if cluster is not None:
            cluster.close()

    def __enter__(self) -> DaskEngine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Closed:
    """The client of a closed engine."""

    def __getattr__(self, name: str) -> Any:
        raise EvaluationError("the Dask engine is closed")


def _explained(exc: BaseException, address: str) -> BaseException:
    if isinstance(exc, ImportError) and "susp_ros" in str(exc):
        return EvaluationError(f"a Dask worker of {address} cannot import susp_ros ({exc}); install the same "
                               "susp_ros on every worker machine")
    return exc


def _check_workers(client: Any, address: str) -> None:
    """Every connected worker imports susp_ros, the version of this process."""
    from .. import __version__

    # a module-level function of the standard library: unpickled on a worker that lacks susp_ros too
    try:
        found = client.run(eval, "__import__('susp_ros').__version__")
    except ImportError as exc:
        raise _explained(exc, address) from None
    other = {w: v for w, v in found.items() if v != __version__}
    if other:
        w, v = next(iter(other.items()))
        raise EvaluationError(f"Dask worker {w} of {address} has susp_ros {v}, this process {__version__}: "
                              "install the same version on every worker machine")


def dask_engine(spec: str, *, retries: int = RETRIES, connect_timeout: float = CONNECT_TIMEOUT,
                worker_timeout: float = WORKER_TIMEOUT) -> DaskEngine:
    """The Dask engine a ``--dask`` value names (see :func:`parse_spec`).

    Raises
    ------
    ConfigError
        A malformed spec.
    EvaluationError
        No scheduler answers at the address within ``connect_timeout``, no worker joins it within
        ``worker_timeout``, or a worker cannot import susp_ros (or has another version).
    """
    kind, arg = parse_spec(spec)
    from distributed import Client

    if kind == "local":
        from distributed import LocalCluster

        n = int(arg)
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                               scheduler_port=0, dashboard_address=None, silence_logs=logging.ERROR,
                               env=dict(_WORKER_ENV),
                               # no dashboard; the scheduler's HTTP server (health, metrics) on a free port
                               scheduler_kwargs={"dashboard_address": "127.0.0.1:0"})
        client = Client(cluster)
        return DaskEngine(client, cluster, name=f"dask local ({n} worker{'s' if n > 1 else ''})", retries=retries)
    address = str(arg)
    try:
        client = Client(address, timeout=connect_timeout)
    except OSError:
        raise EvaluationError(f"no Dask scheduler answered at {address} within {connect_timeout:g} s "
                              "(start one with 'dask scheduler' and workers with "
                              f"'dask worker {address}')") from None
    try:
        try:
            client.wait_for_workers(1, timeout=worker_timeout)
        except (TimeoutError, OSError):
            raise EvaluationError(f"no Dask worker joined the scheduler at {address} within "
                                  f"{worker_timeout:g} s (start one with 'dask worker {address}')") from None
        _check_workers(client, address)
    except BaseException:
        client.close()
        raise
    n = len(client.nthreads())
    return DaskEngine(client, None, name=f"dask {address} ({n} worker{'s' if n > 1 else ''})", retries=retries)
