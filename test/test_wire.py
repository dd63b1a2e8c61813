"""railpad_sim.io.wire: the one definition of each message, its CDR byte for byte rclpy's, its
layout read right by a generic std_msgs reader, old layouts still read, gaps detected."""
import numpy as np
import pytest

from railpad_sim.io.wire import arrays, cdr, command, results, samples
from railpad_sim.io.wire.command import LoadCommand
from railpad_sim.io.wire.samples import GapCheck, SampleBatch

DT = 2.5e-5


def _batch(n, first=987654321, seed=0):
    rng = np.random.default_rng(seed)
    return SampleBatch(first, DT, 987000000, LoadCommand(75e3, 1.5, 1234.5),
                       1e-3 + 1e-9 * rng.standard_normal(n))


def _same_batch(a, b):
    assert (a.first_step, a.dt_s, a.load_start_step, a.command) == \
        (b.first_step, b.dt_s, b.load_start_step, b.command)
    np.testing.assert_array_equal(a.displacement_m, b.displacement_m)


def test_wire_imports_no_rclpy():
    import subprocess
    import sys
    code = ("import sys, railpad_sim.io.wire.samples, railpad_sim.io.wire.results, "
            "railpad_sim.io.wire.command, railpad_sim.io.wire.arrays; "
            "assert not [m for m in sys.modules if m.startswith(('rclpy', 'std_msgs'))]")
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.parametrize("n", [0, 1, 7, 500])
def test_a_generic_reader_reshapes_a_batch_by_its_dims(n):
    """What a plotter does with any Float64MultiArray: data[data_offset:] reshaped by the dims'
    sizes, each dim's stride the product of the sizes inside it: the displacement series."""
    b = _batch(n)
    a = cdr.multiarray_from_cdr(samples.to_cdr(b))
    sizes = [d.size for d in a.dims]
    assert [d.stride for d in a.dims] == [int(np.prod(sizes[i:])) for i in range(len(sizes))]
    assert a.data_offset + int(np.prod(sizes)) == a.data.size
    np.testing.assert_array_equal(np.asarray(a.data)[a.data_offset:].reshape(sizes),
                                  b.displacement_m)
    np.testing.assert_array_equal(cdr.reshape(a), b.displacement_m)
    assert a.dims[0].label == "displacement_m"
    assert dict(zip(samples.HEADER_FIELDS, a.data[:a.data_offset])) == {
        "first_step": b.first_step, "dt_s": DT, "load_start_step": b.load_start_step,
        "static_load_N": 75e3, "amplitude_N": 1.5, "frequency_Hz": 1234.5}


def test_a_generic_reader_reshapes_a_result_and_sees_its_field_names():
    values = dict(zip(results.FIELDS, [25e3, 210.0, 1.0, 1.6e-8, -57.0, 11, 3e-5, True]))
    a = cdr.multiarray_from_cdr(results.to_cdr(values))
    row = cdr.reshape(a)
    assert a.dims[0].label.split(",") == list(results.FIELDS)
    assert dict(zip(a.dims[0].label.split(","), row.tolist())) == \
        {**values, "settled": 1.0}
    assert results.from_cdr(results.to_cdr(values)) == values


def test_the_old_layout_is_refused_by_a_generic_reader_and_read_by_ours():
    """Version 1 ([meta 6, stride 6 + n] x [displacement n], no data_offset) does not reshape:
    that was the defect; our readers still take it, from CDR and from a message."""
    b = _batch(50)
    v1 = cdr.multiarray_to_cdr((cdr.Dim("meta", 6, 56), cdr.Dim("displacement_m", 50, 50)),
                               np.concatenate([b.header(), b.displacement_m]))
    with pytest.raises(ValueError, match="does not describe"):
        cdr.reshape(cdr.multiarray_from_cdr(v1))
    _same_batch(samples.from_cdr(v1), b)
    old = {"layout": {"dim": [{"label": "meta", "size": 6, "stride": 56},
                              {"label": "displacement_m", "size": 50, "stride": 50}],
                      "data_offset": 0}, "data": np.concatenate([b.header(), b.displacement_m])}
    _same_batch(samples.from_msg(old), b)
    assert samples.layout_version(cdr.multiarray_from_cdr(v1)) == 1
    assert samples.layout_version(cdr.multiarray_from_cdr(samples.to_cdr(b))) == 2
    old_result = cdr.multiarray_to_cdr((cdr.Dim("result", 8, 8),), [1, 2, 3, 4, 5, 6, 7, 0])
    assert results.from_cdr(old_result)["settled"] is False


def test_bad_bytes_and_other_layouts_are_refused_not_misread():
    b = _batch(20)
    raw = samples.to_cdr(b)
    other = cdr.multiarray_to_cdr((cdr.Dim("metadata", 6, 6),), [1.0] * 6)
    wrong_size = cdr.multiarray_to_cdr((cdr.Dim("displacement_m", 21, 21),),
                                       np.concatenate([b.header(), b.displacement_m]), 6)
    nan_dt = samples.to_cdr(SampleBatch(1, float("nan"), 0, LoadCommand(), np.zeros(3)))
    for bad in (other, b"\x01\x00\x00\x00" + raw[4:], raw[:20], b"", raw[:-8], wrong_size,
                nan_dt):
        with pytest.raises(ValueError, match="not a"):
            samples.from_cdr(bad)
    with pytest.raises(ValueError, match="a result holds 8 values, got 7"):
        results.to_cdr([0.0] * 7)
    with pytest.raises(ValueError, match="not a sweep result"):
        results.from_cdr(raw)
    with pytest.raises(ValueError, match="not a Float64MultiArray"):
        samples.from_msg({"data": []})


@pytest.mark.parametrize("label, n", [("result", 8), ("x", 0), ("ab", 1), ("abc", 3),
                                      ("node_displacement_m", 5), ("pad_force_N", 2)])
def test_cdr_is_what_rclpy_serialises(label, n):
    """Every message's bytes: rclpy's serialisation of the same message (labels of every
    length modulo 4 and 8), and rclpy's deserialisation of ours is the message."""
    serialization = pytest.importorskip("rclpy.serialization")
    from geometry_msgs.msg import Vector3
    from std_msgs.msg import Float64MultiArray

    def same(mine, msg, cls):
        theirs = serialization.serialize_message(msg)
        # rclpy leaves its alignment padding as it finds it: equal but there, where ours is 0
        assert len(mine) == len(theirs)
        assert all(a == b or a == 0 for a, b in zip(mine, theirs))
        assert serialization.deserialize_message(mine, cls) == msg

    values = np.linspace(-1.5, 2e5, n)
    same(arrays.to_cdr(label, values), arrays.to_msg(label, values), Float64MultiArray)
    assert arrays.from_cdr(arrays.to_cdr(label, values))[0] == label
    cmd = LoadCommand(-25e3 + n, 1.0 / 3.0, 217.5)
    same(command.to_cdr(cmd), command.to_msg(cmd), Vector3)
    assert command.from_cdr(command.to_cdr(cmd)) == cmd == command.from_msg(command.to_msg(cmd))
    result = dict(zip(results.FIELDS, [25e3, 210.0, 1.0, 1.6e-8, -57.0, n, 3e-5, False]))
    same(results.to_cdr(result), results.to_msg(result), Float64MultiArray)
    assert results.from_msg(serialization.deserialize_message(
        results.to_cdr(result), Float64MultiArray)) == result
    b = _batch(n, seed=n)
    same(samples.to_cdr(b), samples.to_msg(b), Float64MultiArray)
    raw = serialization.serialize_message(samples.to_msg(b))
    _same_batch(samples.from_cdr(raw), b)
    _same_batch(samples.from_msg(serialization.deserialize_message(raw, Float64MultiArray)), b)


def test_gap_check_counts_lost_samples_and_restarts_per_stream():
    cmd = LoadCommand()
    check = GapCheck()
    events = []
    for stream, first, n in (("/a", 1, 100), ("/b", 1, 10), ("/a", 101, 100), ("/a", 206, 95),
                             ("/b", 11, 10), ("/a", 301, 50), ("/a", 1, 30), ("/a", 31, 5)):
        gap = check.add(stream, SampleBatch(first, DT, 0, cmd, np.zeros(n)))
        if gap is not None:
            events.append((gap.stream, gap.expected, gap.first_step, gap.missing))
    assert events == [("/a", 201, 206, 5), ("/a", 351, 1, -350)]
    assert (check.lost, check.gaps, check.restarts) == (5, 1, 1)
    assert "5 sample(s) lost (steps 201..205 never arrived)" in \
        samples.Gap("/a", 201, 206).describe()
    assert samples.step_gap(None, SampleBatch(7, DT, 0, cmd, np.zeros(1))) == 0
