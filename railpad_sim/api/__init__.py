"""The public Python API of railpad_sim (also importable as ``import railpad_sim as rs``).

Names and fields listed in docs/contracts.md (:data:`API_NAMES`) are stable: a change to them
is a documented, versioned change (:data:`CONTRACTS_VERSION`).
"""
from railpad_sim.solve.response import LoadHistory  # noqa: F401

from .recordings import (  # noqa: F401
    LoadPointSamples,
    RecordedRun,
    RecordingAnalysis,
    RecordingComparison,
    SweepResults,
    analyze_recording,
    read_recording,
)
from .results import (  # noqa: F401
    DecayResult,
    NonlinearReceptanceResult,
    PassResult,
    ReceptanceResult,
    Response,
    StaticResult,
)
from .track import METHODS, Track  # noqa: F401

#: version of the contracts of docs/contracts.md (columns, JSON keys, MCAP layout, API names)
CONTRACTS_VERSION = 10
#: fingerprint of docs/contracts.md's listings per version (test/test_contracts.py computes it):
#: a listing that changes without a new version fails the test
CONTRACTS_FINGERPRINTS = {1: "93acba2139091588", 2: "115f64137c8ae4a5", 3: "ff1b637112694080",
                          4: "db0f85858cdd9063", 5: "306a5156cbff83f3",
                          6: "350c101c77ecc0ff", 7: "e1c61889bcbb243d",
                          8: "b3be3631ee1ca0c2", 9: "d184ad471da26b8f",
                          10: "655d58a81dacd939"}

API_NAMES = ("Track", "StaticResult", "ReceptanceResult", "NonlinearReceptanceResult",
             "LoadHistory", "Response", "DecayResult", "PassResult", "read_recording",
             "RecordedRun", "LoadPointSamples", "SweepResults", "analyze_recording",
             "RecordingAnalysis", "RecordingComparison", "CONTRACTS_VERSION")

__all__ = list(API_NAMES) + ["METHODS", "API_NAMES"]
