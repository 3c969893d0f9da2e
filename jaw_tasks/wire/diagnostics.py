"""``diagnostic_msgs/DiagnosticArray`` messages of the graph: encoders, the decoder, the levels.

``/jaw/inverse/diagnostics`` carries one status per step (QP status, iterations, timings, tracking
errors); ``/jaw/simulator/diagnostics`` the simulator's counters when it finishes or fails. Values
are strings, floats in ``repr`` so they read back exactly.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import NamedTuple

from jaw_inverse.controller import ControlResult
from jaw_tasks.wire.cdr import CdrError, CdrReader, CdrWriter, FixedLayout
from jaw_tasks.wire.messages import FRAME_ID

OK, WARN, ERROR = 0, 1, 2  # diagnostic_msgs/DiagnosticStatus levels


class Diagnostics(NamedTuple):
    """A decoded one-status ``diagnostic_msgs/DiagnosticArray``."""

    t_ns: int
    level: int
    name: str
    message: str
    values: dict[str, str]


def diagnostics_cdr(name: str, level: int, message: str, t_ns: int, values: Mapping[str, object]) -> bytes:
    """A DiagnosticArray with one status (hardware_id ``jaw``); values as strings."""
    return _diagnostics_texts_cdr(name, level, message, t_ns,
                                  [text for key, value in values.items() for text in (key, str(value))])


def _diagnostics_texts_cdr(name: str, level: int, message: str, t_ns: int, key_values: list[str]) -> bytes:
    """:func:`diagnostics_cdr` with the values given as a flat ``[key, value, key, value, ...]`` list."""
    w = CdrWriter(_diagnostics_prefix().pack(t_ns))
    w.octet(level)
    w.texts((name, message, 'jaw'))
    w.uint32(len(key_values) // 2)
    w.texts(key_values)
    return w.bytes()


@lru_cache(maxsize=1)
def _diagnostics_prefix() -> FixedLayout:
    """The constant start of a one-status DiagnosticArray: header (stamp slot) and the status count."""
    w = CdrWriter()
    t = w.time_slot()
    w.string(FRAME_ID)
    w.uint32(1)
    return w.layout(t, [])


def diagnostics_from_cdr(data: bytes) -> Diagnostics:
    """Decode the first status of a DiagnosticArray."""
    r = CdrReader(data)
    t_ns = r.time()
    r.string()
    if r.uint32() < 1:
        raise CdrError('diagnostics: no status')
    level = r.octet()
    name, message, _ = r.string(), r.string(), r.string()
    values = {}
    for _ in range(r.uint32()):
        key = r.string()
        values[key] = r.string()
    return Diagnostics(t_ns, level, name, message, values)


CONTROLLER_STATUS = 'inverse_controller: tracking QP'


def controller_diagnostics_cdr(control: ControlResult | None, t_ns: int, *, held_steps: int, failed_steps: int,
                               constraint_names: Sequence[str], error: str | None = None,
                               rejected_frames: int = 0, rejection: str = '',
                               extra: Mapping[str, str] | None = None, warn: bool = False) -> bytes:
    """``/jaw/inverse/diagnostics``: OK (solved), WARN (held previous activations), ERROR (failed, ``error``).

    Values (floats in repr, so they round-trip): ``qp_iterations``, ``qp_solve_time_s``,
    ``compute_time_s``, ``position_error_m``, ``orientation_error_rad``, ``held`` (0/1), the
    counters ``held_steps`` and ``failed_steps``, and ``force_error_N.<name>`` (predicted minus
    target force) of each targeted constraint. ``extra`` values are appended (a sampled target
    stream's event and counts); ``warn`` raises an OK step to WARN (its target was extrapolated or held).
    """
    counters = ['held_steps', str(held_steps), 'failed_steps', str(failed_steps)]
    if rejected_frames:  # target frames refused so far; ``rejection``: one since the previous answer (WARN)
        counters += ['rejected_frames', str(rejected_frames), *(('rejection', rejection) if rejection else ())]
    counters += [text for key, value in (extra or {}).items() for text in (key, value)]
    if control is None:
        return _diagnostics_texts_cdr(CONTROLLER_STATUS, ERROR, error or 'failed', t_ns, counters)
    s = control.solution
    texts = ['qp_iterations', str(s.iterations), 'qp_solve_time_s', repr(float(s.solve_time_s)),
             'compute_time_s', repr(control.compute_time_s), 'position_error_m', repr(control.position_error_m),
             'orientation_error_rad', repr(control.orientation_error_rad), 'held', str(int(control.held))]
    for name, force_error in zip(constraint_names, control.force_error_N.tolist()):
        if force_error != 0.0:
            texts += (f'force_error_N.{name}', repr(force_error))
    level = WARN if control.held or rejection or warn else OK
    return _diagnostics_texts_cdr(CONTROLLER_STATUS, level, str(s.status), t_ns,
                                  texts + counters)
