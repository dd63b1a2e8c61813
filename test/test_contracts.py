"""docs/contracts.md lists the columns, keys, layouts and API names the code really has, under
the version the code says."""
import dataclasses
import hashlib
import inspect
import os
import re

import pytest

import railpad_sim as rs
from railpad_sim import api
from railpad_sim.analysis.compare import COMPARE_COLUMNS
from railpad_sim.analysis.passes import SPECTRUM_FIELDS, SPEED_COLUMNS, PassStatistics
from railpad_sim.analysis.records import RESULTS, TRACK_TOPICS
from railpad_sim.io import report
from railpad_sim.io.ros2_types import METADATA_KEY, METADATA_NAME
from railpad_sim.io.wire import results as wire_results
from railpad_sim.io.wire import samples as wire_samples
from railpad_sim.io.wire import transfer as wire_transfer
from railpad_sim.io.wire import wheels as wire_wheels

DOC = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "docs",
                   "contracts.md")


def listings() -> dict:
    text = open(DOC).read()
    return {name: body.split() for name, body in
            re.findall(r"^```contract (\S+)\n(.*?)^```", text, flags=re.S | re.M)}


def fingerprint(lists: dict) -> str:
    blob = "\n".join(f"{k}:{','.join(v)}" for k, v in sorted(lists.items()))
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _fields(cls):
    return [f.name for f in dataclasses.fields(cls)]


def _public_fields(cls):
    return [n for n in _fields(cls) if not n.startswith("_")]


def _public_members(cls):
    return {n for n, _ in inspect.getmembers(cls) if not n.startswith("_")}


def _decay_json() -> dict:
    import numpy as np

    from railpad_sim.analysis.decay import RecordedDecay
    return RecordedDecay(np.zeros(1), np.ones(1), np.ones((1, 1)), np.ones((1, 1), int),
                         np.zeros(2), 1, 0, None, []).to_json()


def code_listings() -> dict:
    st = rs.Track(bays=4).static(1e3).to_json()
    return {
        "receptance_csv": list(report.CSV_COLUMNS),
        "compare_csv": list(COMPARE_COLUMNS),
        "static_json_entry": list(st),
        "static_json_pad": list(st["pads"][0]),
        "track_topics": list(TRACK_TOPICS),
        "sample_meta": list(wire_samples.HEADER_FIELDS),
        "sample_dims": [wire_samples.LABEL],
        "result_fields": list(wire_results.FIELDS),
        "pass_result_fields": list(wire_results.PASS_FIELDS),
        "transfer_dims": list(wire_transfer.DIM_LABELS),
        "transfer_result_fields": list(wire_results.TRANSFER.fields),
        "decay_json": list(_decay_json()),
        "speed_csv": list(SPEED_COLUMNS),
        "wheel_sample_meta": list(wire_wheels.SAMPLE_META),
        "wheel_channels": list(wire_wheels.CHANNELS),
        "pass_json": [f.name for f in dataclasses.fields(PassStatistics)
                      if f.name not in SPECTRUM_FIELDS],
        "mcap_metadata": [METADATA_NAME, METADATA_KEY],
        "api_names": list(api.API_NAMES),
        "StaticResult": _fields(api.StaticResult),
        "ReceptanceResult": _fields(api.ReceptanceResult),
        "Response": _fields(api.Response),
        "NonlinearReceptanceResult": _fields(api.NonlinearReceptanceResult),
        "DecayResult": _fields(api.DecayResult),
        "PassResult": _fields(api.PassResult),
        "LoadPointSamples": _fields(api.LoadPointSamples),
        "SweepResults": _fields(api.SweepResults),
        "RecordedRun": _fields(api.RecordedRun),
        "RecordingAnalysis": _public_fields(api.RecordingAnalysis),
        "RecordingComparison": _public_fields(api.RecordingComparison),
    }


def test_every_listing_matches_the_code():
    doc, code = listings(), code_listings()
    for name, names in code.items():
        assert doc.get(name) == names, f"docs/contracts.md '{name}' differs from the code"
    assert RESULTS == "sweep/results"
    # Track's public members, as a set (order has no meaning there)
    assert set(doc["Track"]) == _public_members(api.Track)


def test_the_api_names_are_importable_from_the_package():
    for name in listings()["api_names"]:
        assert getattr(rs, name) is getattr(api, name)
    assert set(rs._API) == set(api.API_NAMES)


def test_version_and_fingerprint():
    text = open(DOC).read()
    version = int(re.search(r"\*\*Contracts version: (\d+)\*\*", text).group(1))
    assert version == api.CONTRACTS_VERSION == rs.CONTRACTS_VERSION
    assert re.search(rf"^- \*\*{version}\*\*:", text, flags=re.M), "no change-log line"
    got = fingerprint(listings())
    assert api.CONTRACTS_FINGERPRINTS.get(version) == got, (
        f"the listings changed: bump the contracts version and record fingerprint {got}")


def test_the_check_sees_a_renamed_column(monkeypatch):
    monkeypatch.setattr(report, "CSV_COLUMNS", ("static_load_N", "frequency_Hz",
                                                "amplitude", "phase_deg"))
    with pytest.raises(AssertionError, match="receptance_csv"):
        test_every_listing_matches_the_code()
