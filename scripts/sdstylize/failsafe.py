"""Keeps pymeshlab safe after a filter raises (PyMeshLab issue #399).

pymeshlab 2025.7 points a process-wide logger at a MeshSet's log before it runs a filter and
resets it only when the filter succeeds. After a filter raised, the logger still points into
that MeshSet: once the set is destroyed, the next load, save or filter of any set writes into
freed memory (``std::bad_alloc``, "malloc(): unsorted double linked list corrupted",
SIGSEGV). Any filter that then succeeds resets the logger, so `install` wraps
``MeshSet.apply_filter`` and ``MeshSet.apply_filter_script`` (the filter methods pymeshlab
generates call ``apply_filter``): when one raises, a filter that cannot fail (a tetrahedron
made in a scratch MeshSet) runs before the exception goes on. That costs about 0.3 ms per
refusal and nothing when filters succeed; the user's MeshSets are not touched (their filter
scripts and selections stay as they were).

The other state pymeshlab leaves behind after a raise is harmless: its stdout, stderr and
qDebug redirections point at static buffers, so they stay valid whichever set goes first.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import pymeshlab

_INSTALLED = "_sdstylize_failsafe"
_KEPT: list[pymeshlab.MeshSet] = []
"""Scratch sets whose own reset raised (never seen): kept, their log still being pointed at."""


def reset_logger() -> None:
    """Make pymeshlab's logger point nowhere, as after a successful filter: run one on a
    scratch MeshSet. Safe to call at any time; call it after any filter raised if pymeshlab is
    used without `install` (plain ``pymeshlab.load_plugin``)."""
    scratch = pymeshlab.MeshSet()
    try:
        _original(pymeshlab.MeshSet.apply_filter)(scratch, "create_tetrahedron")
    except BaseException:
        _KEPT.append(scratch)
        raise


def _original(method: Callable[..., Any]) -> Callable[..., Any]:
    return getattr(method, "__wrapped__", method)


def _resetting(method: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(method)
    def call(self: pymeshlab.MeshSet, *args: Any, **kwargs: Any) -> Any:
        try:
            return method(self, *args, **kwargs)
        except BaseException:
            reset_logger()
            raise

    setattr(call, _INSTALLED, True)
    return call


def install() -> None:
    """Wrap pymeshlab's filter entry points (once per process) so that a filter that raises
    leaves pymeshlab safe for any later call, including destroying that MeshSet."""
    for name in ("apply_filter", "apply_filter_script"):
        method = getattr(pymeshlab.MeshSet, name)
        if not getattr(method, _INSTALLED, False):
            setattr(pymeshlab.MeshSet, name, _resetting(method))
