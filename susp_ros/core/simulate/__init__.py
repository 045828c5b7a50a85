"""Time-domain simulation of P designs over one road, and the plant's one-step update.

Three paths give the same response, one module each:

* :mod:`.stepper`: :class:`Stepper` advances x[k+1] = Phi x[k] + Bq0 Q[k] +
  Bq1 Q[k+1] + Gd F[k] one step at a time for a population; the plant node
  uses it (P = 1) and so does the evaluator whenever the loop is not linear
  time-invariant at the plant rate (:func:`stepper_response`, :class:`Controller`).
* :mod:`.modal`: :func:`modal_response`, the LTI case in real modal
  coordinates with a vectorised scan (numpy), the reference of the fused kernel.
* :mod:`.fused` (:mod:`.kernel`): :func:`fused_modal_metrics`, the LTI case and
  every episode metric in one compiled (numba) pass per design, used by the
  evaluator; numba is optional (:data:`HAVE_FUSED`).
"""
from __future__ import annotations

from .fused import HAVE_FUSED, fused_modal_metrics
from .modal import modal_blocks, modal_response
from .stepper import Controller, Stepper, stepper_response

__all__ = ["Controller", "Stepper", "HAVE_FUSED", "fused_modal_metrics", "modal_blocks", "modal_response",
           "stepper_response"]
