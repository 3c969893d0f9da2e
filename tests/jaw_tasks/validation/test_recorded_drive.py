"""How ArtiSynth's recorded JawLarynxDemo runs drove their muscles, measured on their own pose and forces.

Independent of our dynamics: the recorded jaw pose puts our lines where ArtiSynth's jaw was, and the
recorded tensions are fitted with our Peck law plus one unknown per muscle. No ``__init__.py`` here:
a ``tests/jaw_tasks`` package would shadow the real ``jaw_tasks`` under pytest's rootdir imports.
"""
from __future__ import annotations

import pytest

from jaw_tasks.validation.recorded_drive import active_gain, excitation_offset
from jaw_tasks.validation.runs_forward import AS_RECORDED


def test_hingeopenchew_closers_carry_a_tone_of_0_001():
    """rat rmt rpt rdm have no input, yet their recorded tension needs e = 0.00099-0.00101 on top of the passive law."""
    fits = excitation_offset('hingeopenchew', '1hingeopenchew.art', ('rat', 'rmt', 'rpt', 'rdm'), (0.03, 0.45))
    for fit in fits:
        assert fit.value == pytest.approx(AS_RECORDED.closer_tone, abs=5e-5), fit.muscle  # measured 0.00099-0.00101
        assert fit.rms_after_N < 0.85 * fit.rms_before_N, fit.muscle  # e.g. rat 0.149 -> 0.019 N
    assert fits[0].rms_after_N < 0.03  # rat: 0.019 N left (2-decimal record)


def test_leftchew_lateral_pterygoids_are_weaker_per_excitation_than_jawmodel_java():
    """Inferior 0.740/0.746, superior 0.590/0.592 of our force per excitation; the closers 0.98-0.99."""
    fits = {f.muscle: f for f in active_gain('leftchew', 'leftchew.art', ('rip', 'lip', 'rsp', 'lsp', 'rat', 'lmt'),
                                             mirrored=True, tone=AS_RECORDED.closer_tone)}
    for muscle, part in (('rip', 'ip'), ('lip', 'ip'), ('rsp', 'sp'), ('lsp', 'sp')):
        assert fits[muscle].value == pytest.approx(AS_RECORDED.force_scale[part], abs=0.01), muscle
        assert fits[muscle].rms_after_N < 0.35 * fits[muscle].rms_before_N, muscle  # e.g. rip 0.77 -> 0.14 N
    assert fits['rat'].value == pytest.approx(1.0, abs=0.03) and fits['lmt'].value == pytest.approx(1.0, abs=0.03)


def test_leftchew_closers_carry_the_same_tone_before_their_inputs_start():
    """All 12 closers, 0.05-0.42 s (mirrored sides): e = 0.00091-0.00112, the same 0.001 as hingeopenchew."""
    closers = tuple(side + m for side in 'rl' for m in ('at', 'mt', 'pt', 'dm', 'sm', 'mp'))
    fits = excitation_offset('leftchew', 'leftchew.art', closers, (0.05, 0.42), mirrored=True)
    assert all(abs(f.value - AS_RECORDED.closer_tone) < 1.5e-4 for f in fits), [(f.muscle, f.value) for f in fits]
    assert all(f.rms_after_N < f.rms_before_N for f in fits)
