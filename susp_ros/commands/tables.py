"""Readable result tables shared by the commands (``susp eval``, ``susp freq``, ``susp eval --method spectral``).

Below every command module, so that they can share them without importing each other.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = ["row_lines", "feasible_line"]


def row_lines(r: dict[str, Any], rows: Sequence[tuple[str, str, str]]) -> list[str]:
    """One line ``text value unit`` per ``(key, text, unit)`` row of result ``r`` (lists: one value per corner)."""
    def fmt(v: Any) -> str:
        return "  ".join(f"{x:.4g}" for x in v) if isinstance(v, list) else f"{v:.4g}"

    return [f"  {text:<42} {fmt(r[k]):>36} {unit}" for k, text, unit in rows]


def feasible_line(r: dict[str, Any]) -> str:
    """``feasible: ...`` with the violated constraints of result ``r``."""
    viol = [f"g{i + 1}={g:.3g}" for i, g in enumerate(r["g"]) if g is not None and g > 0]
    return f"  feasible: {r['feasible']}" + (f"  (violated: {', '.join(viol)})" if viol else "")
