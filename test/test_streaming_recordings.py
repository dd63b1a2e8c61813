"""Recordings are read as streams: ``analyze`` and replay need the memory of a chunk and of the
points' windows, not of the file. Shown on synthetic sweeps written without ROS: a 1x file of
the default sweep's 500 points (5 static loads x 100 frequencies) and a 10x file of the same
points run ten times as long (``settling.max_periods`` 10x, a tolerance no fit meets, so every
check runs to the end), their peak traced memory compared as a ratio."""
import functools
import math
import tracemalloc

import numpy as np
import pytest

from railpad_sim.analysis import recorded
from railpad_sim.io.config import load_track_config
from railpad_sim.io.recording import McapRecorder
from railpad_sim.io.recording_reader import RecordingStream, iter_log_time_order, read_recording
from railpad_sim.io.wire import command, results, samples
from railpad_sim.io.wire.command import LoadCommand
from railpad_sim.io.wire.samples import SampleBatch

DT = 2.5e-5
LOADS = (0.0, 25e3, 50e3, 75e3, 100e3)
FREQS = tuple(500.0 + 5.0 * k for k in range(100))     # 40-80 samples per period
PER_BATCH = 2000
F64MA = "std_msgs/msg/Float64MultiArray"
#: the receptance every synthetic point holds (m/N)
H = 1.2e-9 * np.exp(-0.9j)


def write_sweep(path, max_periods):
    """A sweep recording as sweep_node + track_node write it, every point a pure harmonic of
    receptance H on a static offset, ``max_periods`` periods long."""
    cfg = load_track_config()
    meta = {"track": cfg.to_flat(), "track_node": {"integration.dt_s": DT},
            "sweep": {"settling.window_periods": 2, "settling.min_periods": 4,
                      "settling.max_periods": max_periods, "settling.tolerance": 1e-15,
                      "amplitude_N": 1.0}}
    step = 0
    with McapRecorder(path, meta) as rec:
        rec.max_queued_bytes = 2**40           # not live: nothing may be dropped
        rec.add_topic("/load_point/samples", F64MA, {"reliability": "reliable", "depth": 1000})
        rec.add_topic("/load_command", "geometry_msgs/msg/Vector3")
        rec.add_topic("/sweep/results", F64MA)
        t_ns = 10**9
        for p0 in LOADS:
            for f0 in FREQS:
                cmd = LoadCommand(p0, 1.0, f0)
                rec.write_raw("/load_command", command.to_cdr(cmd), t_ns)
                start = step
                n = math.ceil(max_periods / (f0 * DT)) + 1
                r = np.arange(1, n + 1)
                w = 2 * math.pi * f0 * r * DT
                y = 1e-3 + p0 * 1e-11 + H.real * np.sin(w) + H.imag * np.cos(w)
                for i in range(0, n, PER_BATCH):
                    b = SampleBatch(start + 1 + i, DT, start, cmd, y[i:i + PER_BATCH])
                    t_ns += 50_000_000
                    rec.write_raw("/load_point/samples", samples.to_cdr(b), t_ns)
                step = start + n
                rec.write_raw("/sweep/results", results.to_cdr(
                    [p0, f0, 1.0, abs(H), math.degrees(np.angle(H)), max_periods, 0.0, 0.0]),
                    t_ns)
    return path


def peak_bytes(fn, *args):
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        out = fn(*args)
        return tracemalloc.get_traced_memory()[1] - base, out
    finally:
        tracemalloc.stop()


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("stream")
    return write_sweep(d / "1x.mcap", 20), write_sweep(d / "10x.mcap", 200)


def _read_all(path):
    n = 0
    for m in RecordingStream(path, decode=False):
        n += len(m.data)
    return n


def _read_log_time(path):
    return sum(len(m.data) for m in iter_log_time_order(path))


def test_analyze_memory_is_flat_in_the_file_length(files):
    one, ten = files
    size1, size10 = one.stat().st_size, ten.stat().st_size
    assert 9 < size10 / size1 < 11
    recorded.analyze_recording(one)      # imports, compiled checks and caches: not measured
    peak1, run1 = peak_bytes(recorded.analyze_recording, one)
    peak10, run10 = peak_bytes(recorded.analyze_recording, ten)
    for run, periods in ((run1, 20), (run10, 200)):
        assert len(run.points) == len(LOADS) * len(FREQS)
        # the synthetic receptance comes back (the sweep's checks ran to max_periods)
        got = np.array([p.receptance_m_per_N for p in run.points])
        assert np.max(np.abs(got / H - 1)) < 1e-9
        assert {p.periods for p in run.points} == {periods}
        assert not any(p.settled for p in run.points) and not any(p.gaps for p in run.points)
    ratio = peak10 / peak1
    print(f"\nanalyze: files {size1 / 1e6:.1f} MB and {size10 / 1e6:.1f} MB, peak traced memory "
          f"{peak1 / 1e6:.2f} MB and {peak10 / 1e6:.2f} MB: ratio {ratio:.2f}")
    # a reader holding the file would give ~10; the windows are the same in both files
    assert ratio < 1.5


def test_the_measure_sees_a_reader_that_holds_the_file(files):
    """The same measure on ``read_recording`` (every message held, sorted): about 10."""
    one, ten = files
    read = functools.partial(read_recording, decode=False)
    read(one)
    peak1, _ = peak_bytes(read, one)
    peak10, _ = peak_bytes(read, ten)
    print(f"\nread_recording: ratio {peak10 / peak1:.2f}")
    assert peak10 / peak1 > 5


@pytest.mark.parametrize("reader", [_read_all, _read_log_time])
def test_the_stream_readers_memory_is_flat_in_the_file_length(files, reader):
    """What replay reads with: the linear stream (its first pass, and an incomplete file) and
    the log-time order through the chunk index."""
    one, ten = files
    reader(one)
    peak1, n1 = peak_bytes(reader, one)
    peak10, n10 = peak_bytes(reader, ten)
    assert 9 < n10 / n1 < 11
    print(f"\n{reader.__name__}: peak traced memory {peak1 / 1e6:.2f} MB and "
          f"{peak10 / 1e6:.2f} MB: ratio {peak10 / peak1:.2f}")
    assert peak10 / peak1 < 1.5
