"""The receptance plot's content, read from the matplotlib figure (its lines, marks, labels and
texts), not from pixels: sparse points marked, unsettled points marked, the frequency-domain
reference drawn, a partial sweep marked, the track configuration in the caption."""
import numpy as np
import pytest

from railpad_sim.analysis import recorded
from railpad_sim.io import report
from railpad_sim.io.recording import McapRecorder
from railpad_sim.model.track import Geometry
from railpad_sim.solve.track_config import TrackConfig

plt = pytest.importorskip("matplotlib.pyplot")


def _curve_lines(ax, label):
    return [ln for ln in ax.get_lines() if ln.get_label() == label]


def _legend_texts(ax):
    return [t.get_text() for t in ax.get_legend().get_texts()]


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def test_sparse_points_are_marked_dense_ones_not():
    # 1 Hz steps over 10..200 Hz (dense: 1/990 of the span), then 100 Hz steps to 1000 Hz
    f = np.concatenate([np.arange(10.0, 201.0), np.arange(300.0, 1001.0, 100.0)])
    marks = report.sparse_points(f, f[-1] - f[0])
    assert not marks[:190].any()                      # inside the dense part
    assert marks[190:].all()                          # 200 Hz (gap to 300 Hz) and after
    fig = report.receptance_figure([("P0 = 0 kN", f, np.full(f.size, 1e-9), -np.ones(f.size))])
    ax_a, ax_p = fig.axes
    for ax in (ax_a, ax_p):
        (line,) = _curve_lines(ax, "P0 = 0 kN")
        assert line.get_marker() == "o"
        assert list(line.get_markevery()) == marks.tolist()
    # a uniform grid of up to SPARSE_GAPS + 1 points is marked throughout, a finer one nowhere
    coarse = np.linspace(10.0, 1000.0, report.SPARSE_GAPS + 1)
    fine = np.linspace(10.0, 1000.0, 2 * report.SPARSE_GAPS + 1)
    assert report.sparse_points(coarse, 990.0).all()
    assert not report.sparse_points(fine, 990.0).any()
    assert report.sparse_points(np.array([100.0]), 0.0).tolist() == [True]


def test_unsettled_points_and_the_reference_are_drawn_and_named():
    f = np.array([100.0, 200.0, 300.0, 400.0])
    h = 1e-9 * np.exp(-1j * np.radians([10.0, 40.0, 90.0, 120.0]))
    ref = h * 1.01
    settled = np.array([True, False, True, False])
    curve = report.Curve("P0 = 50 kN", f, np.abs(h), np.degrees(np.angle(h)), settled, ref)
    fig = report.receptance_figure([curve])
    ax_a, ax_p = fig.axes
    (bad,) = _curve_lines(ax_a, report.UNSETTLED_LABEL)
    assert bad.get_marker() == "x" and bad.get_linestyle() == "None"
    np.testing.assert_array_equal(bad.get_xdata(), [200.0, 400.0])
    np.testing.assert_allclose(bad.get_ydata(), 20 * np.log10(np.abs(h[~settled])))
    (ref_line,) = _curve_lines(ax_a, report.REFERENCE_LABEL)
    np.testing.assert_allclose(ref_line.get_ydata(), 20 * np.log10(np.abs(ref)))
    phases = [ln for ln in ax_p.get_lines() if ln.get_color() == ref_line.get_color()
              and ln.get_linestyle() == ref_line.get_linestyle()]
    np.testing.assert_allclose(phases[0].get_ydata(), np.degrees(np.angle(ref)))
    assert {report.UNSETTLED_LABEL, report.REFERENCE_LABEL, "P0 = 50 kN"} <= set(
        _legend_texts(ax_a))
    # the marks are named once however many curves carry them
    fig = report.receptance_figure([curve, report.Curve("P0 = 100 kN", f, np.abs(h),
                                                        np.degrees(np.angle(h)), settled, ref)])
    assert _legend_texts(fig.axes[0]).count(report.UNSETTLED_LABEL) == 1
    assert _legend_texts(fig.axes[0]).count(report.REFERENCE_LABEL) == 1


def test_a_plain_plot_has_no_marks_title_or_partial_note():
    f = np.linspace(10.0, 1000.0, 200)
    fig = report.receptance_figure([("a", f, np.full(f.size, 1e-9), np.zeros(f.size))],
                                   title="plain")
    ax_a = fig.axes[0]
    assert _legend_texts(ax_a) == ["a"]
    assert ax_a.get_title() == "plain" and not ax_a.texts


def test_partial_sweep_and_caption():
    f = np.array([100.0, 200.0])
    cfg = TrackConfig(geometry=Geometry(bays=40))
    caption = report.track_caption(cfg, [1000.0, 1000.0, 30e3])
    assert caption == ("40 bays x 0.6 m, simply supported ends, euler-bernoulli rail, slab "
                       "support, pads linearised, P1 = 1, 30 kN")
    fig = report.receptance_figure([("a", f, [1e-9, 2e-9], [0.0, -10.0])], title="receptance",
                                   caption=caption, partial="2 of 6 planned points")
    ax_a = fig.axes[0]
    head, *lines = ax_a.get_title().split("\n")
    assert head == "receptance (partial: 2 of 6 planned points)"
    assert " ".join(lines) == caption and max(map(len, lines)) <= report.CAPTION_WIDTH
    (note,) = ax_a.texts
    assert note.get_text() == "PARTIAL SWEEP\n2 of 6 planned points"


DT = 2.5e-5
P1 = 1000.0


@pytest.fixture(scope="module")
def interrupted_run(tmp_path_factory):
    """A recording of a sweep of 2 x 2 points interrupted after two (40 bays, no ROS)."""
    from test_analysis import FakeSweep
    cfg = TrackConfig(geometry=Geometry(bays=40))
    path = tmp_path_factory.mktemp("report") / "cut.mcap"
    meta = {"track": cfg.to_flat(), "track_node": {"integration.dt_s": DT},
            "sweep": {"settling.window_periods": 2, "settling.min_periods": 3,
                      "settling.tolerance": 1e-4, "amplitude_N": P1, "points": 4}}
    with McapRecorder(path, meta) as rec:
        FakeSweep(rec, cfg, "/track").run((50e3,), (100.0, 230.0))
    return path


def test_analyze_plot_of_an_interrupted_recording(interrupted_run, tmp_path):
    run = recorded.analyze_recording(interrupted_run)
    assert run.planned_points == 4 and len(run.points) == 2
    run.points[1].settled = False               # as a point the sweep gave up on
    fig = report.run_figure(run)
    ax_a, _ = fig.axes
    title = ax_a.get_title()
    assert title.startswith("load-point receptance from cut.mcap (partial: 2 of 4 planned "
                            "points)\n40 bays x 0.6 m")
    assert "pads linearised, P1 = 1 kN" in " ".join(title.split())
    (curve,) = _curve_lines(ax_a, "P0 = 50 kN")
    assert list(curve.get_markevery()) == [True, True]        # two points: both marked
    (ref,) = _curve_lines(ax_a, report.REFERENCE_LABEL)
    # the recomputed receptance agrees with the FE solution to 1 % in amplitude
    # (test_analysis), i.e. 0.09 dB: the drawn reference lies on the curve to 0.1 dB
    np.testing.assert_allclose(ref.get_ydata(), curve.get_ydata(), atol=0.1)
    np.testing.assert_allclose(ref.get_ydata(), [20 * np.log10(abs(p.fe_receptance_m_per_N))
                                                 for p in run.points])
    (bad,) = _curve_lines(ax_a, report.UNSETTLED_LABEL)
    np.testing.assert_array_equal(bad.get_xdata(), [230.0])
    # the same sweep with its plan complete is not marked partial
    run.planned_points = 2
    fig = report.run_figure(run)
    assert "partial" not in fig.axes[0].get_title() and not fig.axes[0].texts
    out = tmp_path / "r.png"
    report.plot_run(str(out), run)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
