"""railpad_sim: vertical dynamics of a railway track on nonlinear railpads.

The core (everything outside :mod:`railpad_sim.ros`) depends on numpy, scipy and PyYAML only.
The public Python API (:mod:`railpad_sim.api`, docs/python_api.md) is available from here::

    import railpad_sim as rs
    track = rs.Track()                       # or rs.Track.from_config("config/track.yaml")
    h = track.receptance([100.0, 218.0], static_load_N=[0, 100e3])

It is imported on first use, so that ``import railpad_sim.<module>`` stays light.
``railpad_sim.__version__`` is package.xml's version (the one place it is written).
"""
import os
import xml.etree.ElementTree as ET
from importlib.metadata import version

# railpad_sim.api.API_NAMES (test_contracts checks that the two agree)
_API = ("Track", "StaticResult", "ReceptanceResult", "NonlinearReceptanceResult", "LoadHistory",
        "Response", "DecayResult", "PassResult", "read_recording", "RecordedRun",
        "LoadPointSamples", "SweepResults", "analyze_recording", "RecordingAnalysis",
        "RecordingComparison", "CONTRACTS_VERSION")


def _version() -> str:
    """package.xml's ``<version>``: the file beside the package in a source tree, else the
    installed distribution's metadata (setup.py copies it from package.xml)."""
    source = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                          "package.xml")
    if os.path.isfile(source):
        root = ET.parse(source).getroot()
        if root.findtext("name") == "railpad_sim":
            return root.findtext("version", "").strip()
    return version("railpad_sim")


def __getattr__(name):
    if name == "__version__":
        value = globals()["__version__"] = _version()
        return value
    if name in _API:
        from . import api  # lazy: ``import railpad_sim.<module>`` stays light
        return getattr(api, name)
    raise AttributeError(f"module 'railpad_sim' has no attribute {name!r}")


def __dir__():
    return sorted({*globals(), "__version__", *_API})
