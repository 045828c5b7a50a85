"""Engines: map a picklable function over work items, in this process or on a Dask cluster.

A design study (``susp sweep``) and a population of the optimisers are lists of independent work
items (batches of designs and scenarios).  An :class:`Engine` evaluates them: :class:`LocalEngine`
in this process, in order; the Dask engine (:mod:`susp_ros.optim.dask_engine`, ``--dask local`` or
``--dask tcp://HOST:8786``) on a cluster whose splitting, retries and lost workers are Dask's.

Contract, for every engine:

* ``fn`` is a module-level function and every item is picklable (they may cross the network);
* :meth:`Engine.map_unordered` yields ``(index, result)`` as items finish, each index once;
* ``shared`` (if given) is what every item needs (the base episode): it crosses the network once
  (Dask scatters it to the workers) and ``fn`` is called as ``fn(item, shared)``;
* a result depends only on its item (seeds travel inside the items): the numbers are the same
  whatever the engine or the number of workers.
"""
from __future__ import annotations

import argparse
from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol, TypeVar

__all__ = ["Engine", "LocalEngine", "add_engine_arguments", "engine_from_spec", "map_ordered"]

T = TypeVar("T")
R = TypeVar("R")


class Engine(Protocol):
    """What evaluates work items (see the module's contract)."""

    #: one line for logs and benchmarks ("in-process", "dask local (2 workers)", ...)
    name: str

    @property
    def workers(self) -> int:
        """Workers that evaluate items at once (1 in process)."""
        ...

    def map_unordered(self, fn: Callable[..., Any], items: Sequence[Any],
                      shared: Any = None) -> Iterator[tuple[int, Any]]:
        """``(index, fn(items[index][, shared]))`` for every item, in the order they finish."""
        ...

    def close(self) -> None:
        """Release the engine's resources (idempotent)."""
        ...


class LocalEngine:
    """Every item in this process, one after the other."""

    name = "in-process"

    @property
    def workers(self) -> int:
        return 1

    def map_unordered(self, fn: Callable[..., R], items: Sequence[T], shared: Any = None) -> Iterator[tuple[int, R]]:
        for i, item in enumerate(items):
            yield i, (fn(item) if shared is None else fn(item, shared))

    def close(self) -> None:
        return None


def map_ordered(engine: Engine, fn: Callable[..., Any], items: Sequence[Any], shared: Any = None) -> list[Any]:
    """``[fn(item[, shared]) for item in items]`` through ``engine``."""
    out: list[Any] = [None] * len(items)
    for i, r in engine.map_unordered(fn, items, shared):
        out[i] = r
    return out


def engine_from_spec(spec: str | None) -> Engine:
    """The engine a ``--dask`` value names: none or ``""`` is this process; ``local``, ``local:N`` or
    ``tcp://HOST:PORT`` is Dask (:func:`susp_ros.optim.dask_engine.dask_engine`)."""
    if not spec:
        return LocalEngine()
    from .dask_engine import dask_engine  # distributed is imported only when asked for

    return dask_engine(spec)


def add_engine_arguments(p: argparse.ArgumentParser) -> None:
    """``--dask`` on a command that evaluates many episodes (``susp sweep``, ``susp optimize``)."""
    p.add_argument("--dask", metavar="local[:N] | tcp://HOST:PORT", default=None,
                   help="evaluate on Dask: 'local' starts a local cluster on this machine's cores ('local:N' with "
                        "N workers); tcp://HOST:8786 uses a scheduler started with 'dask scheduler' and "
                        "'dask worker' (default: in this process)")
