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
    from railpad_sim.io.recording_reader import read_recording
    assert read_recording(recording).metadata_crc == "ok"
    record_fault("a recording whose metadata has no CRC (read, with a note)", True)


# =============================================================================== item 4


@pytest.fixture(scope="module")
def chunked(tmp_path_factory):
    """A recording of 29 chunks of 16 KiB, its messages and chunk index."""
    from mcap.reader import SeekingReader

    from railpad_sim.io.config import load_track_config
    from railpad_sim.io.recording import McapRecorder
    from railpad_sim.io.recording_reader import read_recording
    from test_analysis import FREQS, LOADS, FakeSweep, metadata
    path = tmp_path_factory.mktemp("chunked") / "rec.mcap"
    config = load_track_config()
    with McapRecorder(path, metadata(config), chunk_size=16384) as rec:
        FakeSweep(rec, config, "/track").run(LOADS, FREQS)
    with open(path, "rb") as f:
        index = sorted((c.chunk_start_offset, c.chunk_length)
                       for c in SeekingReader(f).get_summary().chunk_indexes)
    assert len(index) > 10
    return path, read_recording(path, decode=False).messages, index


def _damage(src, dst, at: int, n: int = 2):
    data = bytearray(src.read_bytes())
    for k in range(at, at + n):
        data[k] ^= 0xFF
    dst.write_bytes(bytes(data))
    return dst


@pytest.mark.parametrize("field, at", [("record length", 1), ("compression length", 37),
                                       ("data length", 41)])
def test_a_damaged_chunk_header_loses_no_intact_data(tmp_path, chunked, field, at):
    """Two bytes of one chunk's length field: analyze dropped 20 of 57 points (rc 0), repair
    kept 307 of 454 messages where mcap's reader and rosbags read all."""
    from railpad_sim.cli.analyze import analyze_recording
    from railpad_sim.io.recording_reader import read_recording
    path, messages, index = chunked
    bad = _damage(path, tmp_path / "bad.mcap", index[len(index) // 2][0] + at)
    rec = read_recording(bad, decode=False)
    assert len(rec.messages) == len(messages) and not rec.truncated, rec.warnings
    assert len(analyze_recording(bad).points) == len(analyze_recording(path).points)
    p = subprocess.run([executable("railpad-sim"), "repair", str(bad)], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    fixed = read_recording(bad, decode=False)
    assert sorted((m.topic, m.log_time_ns, m.data) for m in fixed.messages) == \
        sorted((m.topic, m.log_time_ns, m.data) for m in messages)
    assert not fixed.warnings, fixed.warnings
    record_fault(f"two bytes of one chunk's {field} field (every message read and repaired)",
                 True)


def test_repair_keeps_the_messages_of_a_bad_crc_chunk_that_decode(tmp_path, chunked):
    """A chunk with a bad CRC lost all its messages in repair, intact or not."""
    from railpad_sim.io.recording_reader import read_recording
    path, messages, index = chunked
    offset, length = index[len(index) // 2]
    bad = _damage(path, tmp_path / "crc.mcap", offset + length // 2, 1)   # a sample's byte
    excluded = len(messages) - len(read_recording(bad, decode=False).messages)
    assert excluded > 0
    p = subprocess.run([executable("railpad-sim"), "repair", str(bad)], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    import re
    m = re.search(r"(\d+) of the (\d+) messages parsed in it decode and are kept", p.stderr)
    assert m and int(m.group(1)) == int(m.group(2)) == excluded, p.stderr
    assert len(read_recording(bad, decode=False).messages) == len(messages)
    # one of them holds the damaged byte: kept, as it decodes (the warning says so)
    record_fault(f"a chunk with a bad CRC in repair ({excluded} of its messages decode: kept, "
                 "counted)", True)


def test_a_second_repair_keeps_the_first_backup(tmp_path, chunked):
    path, _, _ = chunked
    cut = tmp_path / "cut.mcap"
    data = path.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    for _ in range(2):
        p = subprocess.run([executable("railpad-sim"), "repair", str(cut)], capture_output=True,
                           text=True, timeout=300)
        assert p.returncode == 0, p.stderr
    assert (tmp_path / "cut.mcap.orig").read_bytes() == data[: len(data) // 2]
    assert (tmp_path / "cut.mcap.orig.1").is_file()
    assert "(original: " + str(tmp_path / "cut.mcap.orig.1") + ")" in p.stderr, p.stderr
    record_fault("a second in-place repair (FILE.orig kept, FILE.orig.1 written)", True)


# =============================================================================== item 10


def test_replay_imports_no_package_a_schema_names(tmp_path):
    """replay_node imported any installed top-level package named in a recording's schema
    (``pkg/msg/X`` imports ``pkg`` first): a stand-in package on the path proves it."""
    import sys

    from railpad_sim.ros.replay_node import ReplayError, message_class
    pkg = tmp_path / "evil_pkg"
    (pkg / "msg").mkdir(parents=True)
    (pkg / "__init__.py").write_text("import os\nos.environ['EVIL_PKG_IMPORTED'] = '1'\n")
    (pkg / "msg" / "__init__.py").write_text("class X:\n    pass\n")
    sys.path.insert(0, str(tmp_path))
    import os
    try:
        for name in ("evil_pkg/msg/X", "evil_pkg/X"):
            with pytest.raises(ReplayError, match="is not replayed"):
                message_class(name)
        assert "EVIL_PKG_IMPORTED" not in os.environ and "evil_pkg" not in sys.modules
    finally:
        sys.path.remove(str(tmp_path))
        os.environ.pop("EVIL_PKG_IMPORTED", None)
        sys.modules.pop("evil_pkg", None)
        sys.modules.pop("evil_pkg.msg", None)
    assert message_class("std_msgs/msg/Float64MultiArray").__name__ == "Float64MultiArray"
    record_fault("replay of a schema naming an installed package (not imported)", True)
