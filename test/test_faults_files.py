"""Fault cases of issue 31 on recordings: altered metadata, damaged chunk headers, repair's
backups, schema text. Each case logged with conftest.record_fault (test_faults.py)."""
import subprocess

import pytest

from conftest import executable, record_fault
from test_faults import _one_line


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    from test_analysis import make_recording
    path = tmp_path_factory.mktemp("rec") / "sweep.mcap"
    make_recording(path)
    return path


def _edited(src, dst, old: bytes, new: bytes):
    data = src.read_bytes()
    assert data.count(old) == 1, data.count(old)
    dst.write_bytes(data.replace(old, new))
    return dst


# =============================================================================== item 3


def test_altered_metadata_is_refused(tmp_path, recording):
    """One byte of the metadata record (EI 6400000 -> 8400000): analyze gave rc 0 and a
    10.6 % frequency-domain deviation."""
    bad = _edited(recording, tmp_path / "ei.mcap", b'"rail.bending_stiffness_N_m2": 6400000',
                  b'"rail.bending_stiffness_N_m2": 8400000')
    line = _one_line(["railpad-sim", "analyze", str(bad)])
    assert "changed after it was written" in line and "not analysed" in line, line
    line = _one_line(["railpad-sim", "repair", str(bad)])
    assert "CRC mismatch" in line, line
    record_fault("one byte of the recording's metadata changed (analyze and repair refuse)",
                 True)


def test_metadata_without_a_crc_reads_with_a_note(tmp_path, recording):
    old = _edited(recording, tmp_path / "old.mcap", b"config_json_crc32", b"config_json_crcXX")
    p = subprocess.run([executable("railpad-sim"), "analyze", str(old)], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "metadata carries no CRC" in p.stdout, p.stdout[:2000]
    from railpad_sim.recording import read_recording
    assert read_recording(recording).metadata_crc == "ok"
    record_fault("a recording whose metadata has no CRC (read, with a note)", True)
