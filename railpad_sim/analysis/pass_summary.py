"""One vehicle pass in process (:class:`railpad_sim.api.PassResult`): its summary, the
contact-force spectrum, the history and envelope CSVs and the plot."""
from __future__ import annotations

import math
import os

import numpy as np

from railpad_sim.analysis.passes import contact_spectrum
from railpad_sim.io import report

CSV_WHEEL_COLUMNS = ("x_m", "contact_force_N", "wheel_displacement_m", "rail_displacement_m")
ENVELOPE_COLUMNS = ("pad_x_m", "peak_force_N", "static_force_N")


def spectrum(result):
    """(frequency Hz, one-sided amplitude N) of the leading wheel's contact force over the pass
    (mean removed, Hann window), for the sleeper-passing check v/d."""
    t, F = result.time_s, result.contact_force_N[:, 0]
    return contact_spectrum(float(np.mean(np.diff(t))) if t.size > 1 else 1.0, F)


def summary(result) -> dict:
    """Per pass: peak and RMS contact force, dynamic amplification over the static load,
    losses of contact, the peak pad force, the sleeper-passing frequency v/d and the track's
    features (description, from_m, to_m; [] on a uniform track); with a vehicle also
    ``wheelsets`` (each one's static load, peak and RMS contact force, amplification and
    losses of contact) and ``peak_body_acceleration`` (m/s^2 or rad/s^2 per body dof)."""
    F = result.contact_force_N
    P = np.asarray(result.spec.wheels.loads_N)
    out: dict = {"peak_contact_force_N": float(F.max()) if F.size else math.nan,
                 "rms_contact_force_N": float(np.sqrt(np.mean(F ** 2))) if F.size else math.nan,
                 "dynamic_amplification": float(np.max(F.max(axis=0) / np.where(P > 0, P, np.nan)))
                 if F.size else math.nan,
                 "losses_of_contact": int(result.losses_of_contact.sum()),
                 "pad_separations": int(result.pad_separations),
                 "peak_pad_force_N": float(np.nanmax(result.pad_peak_force_N))
                 if np.isfinite(result.pad_peak_force_N).any() else math.nan,
                 "sleeper_passing_Hz": float(np.mean(result.speed_m_s) / result.pad_spacing_m),
                 "features": [f.to_json() for f in getattr(result, "features", ())]}
    f, a = spectrum(result)
    if f.size > 2:
        out["spectrum_peak_Hz"] = float(f[1:][np.argmax(a[1:])])
    acc = getattr(result, "body_acceleration", None)
    if acc is not None and acc.shape[1] and F.size:     # a vehicle: per wheelset, per body dof
        out["wheelsets"] = [
            {"static_load_N": float(P[j]), "peak_contact_force_N": float(F[:, j].max()),
             "rms_contact_force_N": float(np.sqrt(np.mean(F[:, j] ** 2))),
             "dynamic_amplification": float(F[:, j].max() / P[j]) if P[j] > 0 else math.nan,
             "losses_of_contact": int(result.losses_of_contact[j])}
            for j in range(F.shape[1])]
        out["peak_body_acceleration"] = {
            name: float(np.max(np.abs(acc[:, i])))
            for i, name in enumerate(result.body_dof_names)}
    return out


def write_csv(path: str, result) -> str:
    """The history CSV at ``path`` and the envelope CSV beside it (``*_envelope.csv``); returns
    the envelope's path. With a vehicle the history adds ``acceleration@<dof>`` per body and
    bogie dof (m/s^2, pitch rad/s^2; ``body_z``, ``body_pitch``, ``bogie_1_z``, ...)."""
    k = result.contact_force_N.shape[1]
    names = ["time_s", "speed_m_s"]
    cols = [result.time_s, result.speed_m_s]
    arrays = (result.wheel_x_m, result.contact_force_N, result.wheel_displacement_m,
              result.rail_displacement_m)
    for j in range(k):
        for name, arr in zip(CSV_WHEEL_COLUMNS, arrays):
            names.append(f"{name}@wheel{j}")
            cols.append(arr[:, j])
    acc = getattr(result, "body_acceleration", np.zeros((0, 0)))
    for i, dof in enumerate(getattr(result, "body_dof_names", ())):   # a vehicle's bodies
        names.append(f"acceleration@{dof.replace(' ', '_')}")
        cols.append(acc[:, i])
    report.write_columns(path, names, cols)
    stem, ext = os.path.splitext(path)
    env = f"{stem}_envelope{ext or '.csv'}"
    report.write_columns(env, ENVELOPE_COLUMNS, [result.pad_x_m, result.pad_peak_force_N,
                                                  result.static_pad_force_N])
    return env


def plot(path: str, result, title: str = "") -> None:
    """Contact force against distance (every wheel), its spectrum with v/d marked, and the
    pad-force envelope along the rail beside the static pad forces, the track's features
    shaded along both distance axes; with a vehicle also the bodies' and bogies' bounce
    accelerations against distance."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    acc = getattr(result, "body_acceleration", np.zeros((0, 0)))
    vehicle = acc.shape[1] > 0
    fig, ax = plt.subplots(4 if vehicle else 3, 1, figsize=(8, 12 if vehicle else 9))
    for j in range(result.contact_force_N.shape[1]):
        ax[0].plot(result.wheel_x_m[:, j], result.contact_force_N[:, j] / 1e3,
                   label=f"wheel {j}")
    features = getattr(result, "features", ())
    x = result.wheel_x_m
    if x.size:          # the features on the distance the wheels covered
        lo, hi = float(np.min(x)), float(np.max(x))
        report.mark_features(ax[0], [f for f in features if f.to_m >= lo and f.from_m <= hi])
        ax[0].set_xlim(lo, hi)
    ax[0].set_xlabel("wheel position (m)")
    ax[0].set_ylabel("contact force (kN)")
    ax[0].legend(loc="best")
    f, a = spectrum(result)
    if f.size:
        ax[1].semilogy(f[1:], np.maximum(a[1:], 1e-3))
        fd = float(np.mean(result.speed_m_s) / result.pad_spacing_m)
        ax[1].axvline(fd, color="k", ls="--", label=f"v/d = {fd:.1f} Hz")
        ax[1].set_xlim(0, min(f[-1], 20 * fd))
        ax[1].legend(loc="best")
    ax[1].set_xlabel("frequency (Hz)")
    ax[1].set_ylabel("contact force, wheel 0 (N)")
    ax[2].plot(result.pad_x_m, result.pad_peak_force_N / 1e3, ".-", label="peak over the pass")
    ax[2].plot(result.pad_x_m, result.static_pad_force_N / 1e3, ":", label="static at start")
    report.mark_features(ax[2], features)
    ax[2].set_xlabel("pad position (m)")
    ax[2].set_ylabel("pad force (kN)")
    ax[2].legend(loc="best")
    if vehicle:     # bounce accelerations of bodies and bogies against the leading wheelset
        for i, name in enumerate(result.body_dof_names):
            if "pitch" not in name:
                ax[3].plot(result.wheel_x_m[:, 0], acc[:, i], label=name)
        ax[3].set_xlabel("leading wheelset position (m)")
        ax[3].set_ylabel("acceleration (m/s$^2$)")
        ax[3].legend(loc="best", fontsize="small")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
