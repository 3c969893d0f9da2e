"""ArtiSynth probe readers: every reference file read, known values, interpolation, bad files refused."""
from __future__ import annotations

import numpy as np
import pytest

from jaw_tasks.io.artisynth_probes import (
    ProbeFormatError,
    read_artisynth_objects,
    read_probe_data,
    read_probe_definitions,
)
from tests.support.paths import REFERENCE

DATA_FILES = sorted(p for p in REFERENCE.rglob('*') if p.suffix in ('.txt', '.raw'))


DEFINITION_FILES = sorted(p for p in REFERENCE.rglob('*') if p.suffix in ('.art', '.probes'))


def test_reference_folder_is_complete_and_licensed():
    assert {p.name for p in REFERENCE.iterdir() if p.is_dir()} >= {
        'inverse', 'hingeopenchew', 'leftchew', 'rightchew', 'stiffness', 'incisorForce', 'stability'}
    assert (REFERENCE / 'LICENSE').read_text().strip() and 'ArtiSynth' in (REFERENCE / 'NOTICE').read_text()
    assert len(DATA_FILES) == 161 and len(DEFINITION_FILES) == 18


@pytest.mark.parametrize('path', DATA_FILES, ids=lambda p: str(p.relative_to(REFERENCE)))
def test_every_data_file_reads_or_is_refused_as_empty(path):
    if path.stat().st_size == 0:  # rightchew's outputs were never recorded
        with pytest.raises(ProbeFormatError, match='empty probe file'):
            read_probe_data(path)
        return
    data = read_probe_data(path)
    assert data.values.ndim == 2 and data.values.shape[0] == len(data.times_s)
    assert np.all(np.isfinite(data.values)) and np.all(np.diff(data.times_s) > 0)
    assert data.interpolation in ('Linear', 'Cubic', 'Step') and data.scale > 0
    assert 0.0 <= data.start_s <= data.stop_s <= 31.0  # nanosecond headers converted to seconds


@pytest.mark.parametrize('path', DEFINITION_FILES, ids=lambda p: str(p.relative_to(REFERENCE)))
def test_every_definition_file_reads(path):
    if path.parent.name == 'controlpanels':
        with pytest.raises(ProbeFormatError, match='ControlPanel, not probe definitions'):
            read_probe_definitions(path)
        (panel,) = read_artisynth_objects(path)
        assert [c['property'].split(':')[0].rsplit('/', 1)[-1] for c in panel['children']] == [
            'ant_scar', 'med_scar', 'post_scar']
        return
    probes = read_probe_definitions(path)
    assert probes and all(p.kind.endswith('Probe') for p in probes)
    for probe in probes:
        if probe.attached_file and probe.kind.startswith('NumericInput') and probe.active:
            assert (path.parent / probe.attached_file).exists(), probe.attached_file


def test_nanosecond_header_and_linear_values():
    mag = read_probe_data(REFERENCE / 'incisorForce/incForceMag.txt')
    assert (mag.start_s, mag.stop_s, mag.scale, mag.interpolation) == (0.0, 10.0, 1.0, 'Linear')
    np.testing.assert_array_equal(mag.times_s, [1.0, 5.0, 9.0])
    np.testing.assert_allclose(mag.at([1.0, 3.0, 5.0, 7.0, 9.0])[:, 0], [0.0, 1.7, 3.4, 1.7, 0.0], atol=1e-12)
    np.testing.assert_array_equal(mag.at([0.2, 9.9])[:, 0], [0.0, 0.0])  # end values held
    assert mag.at(5.0).shape == (1,)


def test_start_and_time_scale_map_knots_to_model_time_and_cubic_is_exact_at_knots():
    rat = read_probe_data(REFERENCE / 'hingeopenchew/rat.txt')
    assert rat.start_s == pytest.approx(0.438) and rat.stop_s == pytest.approx(1.252)
    assert rat.scale == pytest.approx(0.2593384146341464) and rat.interpolation == 'Cubic'
    assert rat.times_s[1] == pytest.approx(0.438 + 0.2593384146341464 * 0.282488031)
    np.testing.assert_allclose(rat.at(rat.times_s), rat.values, rtol=0, atol=1e-15)
    assert rat.values[2, 0] == pytest.approx(0.14574999999999994)


def test_cubic_is_catmull_rom_hermite_not_linear():
    force = read_probe_data(REFERENCE / 'stiffness/incforce.txt')
    assert force.interpolation == 'Cubic' and force.stop_s == 20.0 and force.width == 3
    # knot 0 (t=0, 0 mN), one-sided slope 8000 mN/s; knot 1 (t=0.5, 4000 mN), slope (0 - 0)/1 = 0
    # Hermite at the middle: 0.125 * 0.5 * 8000 + 0.5 * 4000 = 2500 mN (linear: 2000)
    assert force.at(0.25)[2] == pytest.approx(2500.0, abs=1e-9)
    # interior: knots 0.5 (4000), 1.0 (0), slopes (0-0)/1 = 0 and (-4000-4000)/1 = -8000
    # at 0.75: 0.5*4000 + 0.5*0 + 0.125*0.5*0 - 0.125*0.5*(-8000) = 2500
    assert force.at(0.75)[2] == pytest.approx(2500.0, abs=1e-9)
    linear = read_probe_data(REFERENCE / 'incisorForce/incForceMag.txt')
    assert linear.at(2.0)[0] == pytest.approx(0.85)


def test_headerless_raw_output_and_seconds_header():
    disp = read_probe_data(REFERENCE / 'hingeopenchew/incisorDisp.raw')
    assert disp.width == 3 and disp.times_s[0] == pytest.approx(0.001)
    np.testing.assert_allclose(np.diff(disp.times_s), 0.001, atol=1e-9)
    pose = read_probe_data(REFERENCE / 'hingeopenchew/jawPose.raw')
    assert pose.width == 16 and pose.values[0, 0] == 1.0 and pose.values[0, 15] == 1.0
    target = read_probe_data(REFERENCE / 'inverse/target_positions.txt')
    assert (target.start_s, target.stop_s, target.interpolation) == (0.002, 1.002, 'Cubic')
    np.testing.assert_allclose(target.at(0.002), [0.0, -47.9584, 41.7642])
    empty = read_probe_data(REFERENCE / 'inverse/input_excitations.txt')
    assert empty.values.shape == (0, 25)
    with pytest.raises(ProbeFormatError, match='no data rows'):
        empty.at(0.5)


def test_stability_positions_use_the_old_marker():
    pos = read_probe_data(REFERENCE / 'stability/pos.txt')
    np.testing.assert_allclose(pos.values[0], [0.0, -46.9584, 41.7642])
    assert pos.stop_s == pytest.approx(30.1)


def test_probe_definitions_give_column_meanings():
    probes = read_probe_definitions(REFERENCE / 'inverse/0probes.art')
    computed = next(p for p in probes if p.attached_file == 'computed_excitations.txt')
    assert len(computed.props) == 25 and computed.component_names[:2] == ('bi_at', 'bi_mt')
    assert set(computed.property_names) == {'excitation'}
    hinge = {p.attached_file: p for p in read_probe_definitions(REFERENCE / 'hingeopenchew/1hingeopenchew.art')}
    assert not hinge['rat.txt'].active and hinge['rad.txt'].active
    assert hinge['rad.txt'].interpolation == 'Cubic' and hinge['lad.txt'].start_s == pytest.approx(0.002)


@pytest.mark.parametrize('text, message', [
    ('0 1 1\nLinear 2 explicit\n0.0 1.0\n', 'expected a time and 2 values'),
    ('0 1\nLinear 1 explicit\n0.0 1.0\n', 'header must be "start stop scale"'),
    ('0 1 1\nSpline 1 explicit\n0.0 1.0\n', 'interpolation'),
    ('0 1 1\nLinear 1 explicit\n0.5 1.0\n0.2 2.0\n', 'increase strictly'),
    ('0 1 1\nLinear 1 explicit\n0.0 abc\n', 'expected numbers'),
    ('0 1 0\nLinear 1 explicit\n0.0 1.0\n', 'time scale must be > 0'),
    ('0 1 1\nLinear 1 explicit\n0.0 nan\n', 'non-finite'),
    ('', 'empty probe file'),
])
def test_malformed_data_files_are_refused_with_the_line(tmp_path, text, message):
    path = tmp_path / 'bad.txt'
    path.write_text(text)
    with pytest.raises(ProbeFormatError, match=message) as err:
        read_probe_data(path)
    assert 'bad.txt' in str(err.value)


@pytest.mark.parametrize('text, message', [
    ('[ NumericInputProbe [ name="x" ', 'unbalanced'),
    ('[ NumericInputProbe [ name ] ]', 'key=value'),
    ('[ NumericInputProbe [ stopTime=abc ] ]', 'stopTime must be a number'),
    ('[ NumericInputProbe ]', 'expected "NumericInputProbe \\[ ... \\]"'),
])
def test_malformed_definition_files_are_refused(tmp_path, text, message):
    path = tmp_path / 'bad.art'
    path.write_text(text)
    with pytest.raises(ProbeFormatError, match=message):
        read_probe_definitions(path)
