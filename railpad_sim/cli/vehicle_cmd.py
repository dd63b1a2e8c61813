"""``railpad-sim vehicle NAME|FILE ...``: a vehicle's (a train's) static wheel loads and its
natural frequencies and mode shapes on a rigid track."""
from __future__ import annotations

import json

import numpy as np

from railpad_sim.io.vehicle_file import library, load_vehicle
from railpad_sim.model.vehicle import assemble


def describe(names: list[str]) -> dict:
    """What ``railpad-sim vehicle`` prints, as a dict (JSON-ready)."""
    vs = [load_vehicle(n) for n in names]
    model = assemble(vs)
    P = model.static_wheel_loads_N()
    f, phi = model.rigid_track_modes()
    body = [model.dof_names[i] for i in model.body_dofs]
    modes = []
    for j in range(f.size):
        shape = phi[:, j] / phi[np.argmax(np.abs(phi[:, j])), j]   # largest component 1
        modes.append({"frequency_Hz": float(f[j]),
                      "shape": {n: float(x) for n, x in zip(body, shape) if abs(x) > 1e-9}})
    return {"vehicles": [{"name": v.name, "source": v.source, "notes": v.notes,
                          "one_rail": v.one_rail().__dict__} for v in vs],
            "wheelset_offsets_m": model.wheel_offsets_m.tolist(),
            "static_wheel_loads_N": P.tolist(),
            "weight_on_rail_N": float(sum(v.weight_on_rail_N for v in vs)),
            "rigid_track_modes": modes}


def cmd_vehicle(args) -> int:
    out = describe(args.vehicle)
    if args.json:
        print(json.dumps(out))
        return 0
    for v in out["vehicles"]:
        print(f"{v['name']}: {v['source']}")
        if v["notes"]:
            print(f"  notes: {v['notes']}")
        r = v["one_rail"]
        print("  one rail (half the vehicle): " + ", ".join(f"{k} {x:g}" for k, x in r.items()))
    print("static wheel loads on one rail (gravity through the suspension):")
    for j, (o, p) in enumerate(zip(out["wheelset_offsets_m"], out["static_wheel_loads_N"])):
        print(f"  wheelset {j + 1}: {o:8.3f} m behind the first, {p / 1e3:10.4f} kN")
    total = sum(out["static_wheel_loads_N"])
    print(f"  sum {total / 1e3:.4f} kN = the weight on the rail {out['weight_on_rail_N'] / 1e3:.4f}"
          " kN")
    print("natural frequencies on a rigid track (wheelsets held; undamped; mode shapes scaled "
          "to a largest component of 1, m and rad):")
    for m in out["rigid_track_modes"]:
        shape = ", ".join(f"{n} {x:+.4f}" for n, x in m["shape"].items())
        print(f"  {m['frequency_Hz']:9.4f} Hz: {shape}")
    return 0


def register(sub):
    """Add the ``vehicle`` subcommand to ``railpad-sim``'s subparsers."""
    p = sub.add_parser(
        "vehicle", help="a vehicle's static wheel loads and rigid-track modes",
        description="A vehicle (or a train: several, the first leading) from the library ("
                    + ", ".join(library()) + ") or a vehicle file (YAML): its static wheel "
                    "loads on one rail and its natural frequencies and mode shapes on a rigid "
                    "track (wheelsets held: the eigenproblem of the bodies and bogies).")
    p.add_argument("vehicle", nargs="+", metavar="NAME|FILE",
                   help="a library vehicle or a vehicle file; several make a train")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_vehicle)
