"""``uvms-pin info``: the model of a scenario, as the library computes it.

Masses, volumes, buoyancy and added mass come from the plant's own
hydrodynamic model (:class:`uvms_pin.physics.hydro.HydroModel`: ``volume``,
``buoyant_mass``, the spatial added-mass matrices ``A``) and from
``Plant.hydro_terms`` (the joint-space ``M_A``): nothing is recomputed here.
A scenario with a ``[vehicle]`` adds the vehicle (:func:`vehicle_info`): its buoyancy is the
plant's own (``Plant.hull_buoyancy``: the set's B scaled to the scenario's rho and g).
Each hydrodynamic cylinder is listed with where it comes from
(``RobotModel.cylinder_sources``: the URDF's collision cylinder, given in the
scenario, or fitted to the link's collision geometry).
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np

from ..config import build_plant, spec_to_dict
from ..report import format_table
from .common import EXIT_OK, add_scenario_args, echo, load_spec

__all__ = ["add_parser", "command", "model_info", "arm_info", "vehicle_info"]


def add_parser(sub) -> None:
    """Register ``info``."""
    p = sub.add_parser("info", help="print the model: masses, buoyancy, added mass, motors, water",
                       description="Print the scenario's model: per link mass, volume, buoyancy, net weight, "
                                   "added mass, hydrodynamic cylinder; motor constants; hydrodynamic "
                                   "coefficients; with a [vehicle]: its mass, weight and buoyancy at the "
                                   "scenario's water, added mass and thrusters.")
    add_scenario_args(p)
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    p.set_defaults(func=command)


def _floats(a) -> list:
    return [float(x) for x in np.asarray(a, float)]


def _coefficients(c) -> dict:
    return {"Cdn": c.Cdn, "Cdt": c.Cdt, "Ca": c.Ca, "m_axial": "auto" if c.m_axial is None else c.m_axial,
            "dn": c.dn, "dt": c.dt}


def _geometry(plant):
    """The hydrodynamic model of the plant's bodies; for a dry plant, the one it would have in water."""
    from ..physics.hydro import HydroModel

    if plant.hydro_params.enabled or plant.arm.missing_geometry:
        return plant.hydro                 # (dry, and some link has no cylinder: no bodies to list)
    return HydroModel(plant.arm, dataclasses.replace(plant.hydro_params, enabled=True))


def vehicle_info(spec) -> dict:
    """The vehicle of a floating spec as a JSON-ready dict (the ``vehicle`` entry of :func:`model_info`).

    Keys: ``name``, ``mass`` (kg), ``weight`` ``m g`` at the scenario's gravity (N), ``buoyancy``
    ``B`` at the scenario's ``rho`` and ``g`` (the set's B scaled by ``rho g / (rho_set g_set)``,
    N, as the plant applies it), ``net_weight`` ``W - B`` (N, positive sinks), ``rho_source``,
    ``g_source``, ``buoyancy_source`` (the set's B, N), ``added_mass_diagonal`` (6: kg, kg, kg,
    kg m^2 ...), ``linear_damping_diagonal``, ``quadratic_damping``, ``dimensions`` (m),
    ``mount`` (xyz m, rpy rad), ``actuation``, ``thrusters`` (name, position (m), axis, time
    constant (s), thrust limits (N)), ``setpoint``, ``sources``.
    """
    from ..physics.thrusters import as_curve

    plant = build_plant(spec)
    v = spec.vehicle.params()
    g = float(np.linalg.norm(plant.robot.gravity_vector))
    B = float(plant.hull_buoyancy[0]) if plant.hull_buoyancy else 0.0
    thrusters = []
    for t in v.thrusters:
        f_min, f_max = as_curve(t.curve).limits
        thrusters.append({"name": t.name, "position": _floats(t.position), "axis": _floats(t.axis),
                          "time_constant": float(t.time_constant), "f_min": float(f_min), "f_max": float(f_max)})
    sk = spec.station_keeping
    return {"name": v.name, "parameter_set": spec.vehicle.name_or_path, "mass": float(v.mass),
            "weight": float(v.mass * g), "buoyancy": B, "net_weight": float(v.mass * g - B),
            "rho": float(spec.hydro.rho), "gravity": g, "rho_source": float(v.rho_source),
            "g_source": float(v.g_source), "buoyancy_source": float(v.buoyancy),
            "added_mass_diagonal": _floats(np.diag(np.asarray(v.added_mass, float))),
            "linear_damping_diagonal": _floats(np.diag(np.asarray(v.linear_damping, float))),
            "quadratic_damping": _floats(v.quadratic_damping), "dimensions": _floats(v.dimensions),
            "mount": {"xyz": list(spec.vehicle.mount_xyz), "rpy": list(spec.vehicle.mount_rpy)},
            "munk": spec.vehicle.munk, "actuation": spec.vehicle.actuation, "thrusters": thrusters,
            "setpoint": {"xyz": list(sk.setpoint_xyz), "rpy": list(sk.setpoint_rpy)},
            "max_step": float(plant.max_step), "sources": str(getattr(v, "sources", ""))}


def model_info(spec) -> dict:
    """The model of a run as a JSON-ready dict; a floating spec adds ``vehicle`` (:func:`vehicle_info`).

    For a floating spec the arm's entries are those of the arm alone (its links, water and
    motors are the same on the vehicle); ``max_step`` is then the whole UVMS's.
    """
    if not spec.floating:
        return arm_info(spec)
    arm = dataclasses.replace(spec, vehicle=None, station_keeping=None, disturbance=(), auto_seeds=())
    out = arm_info(arm)
    out["vehicle"] = vehicle_info(spec)
    out["max_step"] = min(out["max_step"], out["vehicle"]["max_step"])
    return out


def arm_info(spec) -> dict:
    """The model of a run (a :class:`~uvms_pin.config.RunSpec`) as a JSON-ready dict (``uvms-pin info --json``).

    Keys: ``scenario``, ``arm`` (urdf, ee_frame, joints), ``links`` (per joint: mass
    and nominal mass (kg), volume (m^3), buoyancy ``rho V`` (kg) and its force (N),
    net weight ``(m - rho V) g`` (N, positive sinks), added mass ``M_A[j, j]`` at
    q = 0 and the trace of the link's spatial added-mass matrices), ``bodies``
    (per hydrodynamic cylinder: length and diameter (m), ``source`` "urdf",
    "given" or "fit" (``RobotModel.cylinder_sources``), volume, buoyant mass, transverse added mass ``m' L``
    (kg), trace of ``A_i``), ``motors``, ``hydro`` (with the coefficients in
    force on each link), ``controllers`` (label -> type), ``max_step`` (s).
    """
    plant = build_plant(spec)
    arm, hp = plant.arm, plant.hydro_params
    hm = _geometry(plant)
    nominal = spec.robot.nominal()
    g = float(np.linalg.norm(arm.gravity_vector))
    n = arm.n
    MA = plant.hydro_terms(np.zeros(n), np.zeros(n)).M_A
    added = hp.enabled and hp.added_mass
    bodies = []
    vol, trace = np.zeros(n), np.zeros(n)
    for b, c in enumerate(hm.bodies):
        A_lin, e = hm.A[b, :3, :3], hm.axis[b]          # A_lin = m' L (I - e e^T) + m_axial e e^T
        tr = float(np.trace(hm.A[b])) if added else 0.0
        bodies.append({"link": c.link, "joint": arm.joint_names[c.joint], "length": c.length,
                       "diameter": c.diameter, "source": arm.cylinder_sources.get(c.link, "urdf"),
                       "volume": float(hm.volume[b]), "buoyant_mass": float(hm.buoyant_mass[b]),
                       "transverse_added_mass": float(np.trace(A_lin) - e @ A_lin @ e) / 2.0,
                       "added_mass_trace": tr})
        vol[c.joint] += hm.volume[b]
        trace[c.joint] += tr
    buoy = hm.rho * vol if (hp.enabled and hp.buoyancy) else np.zeros(n)
    links = []
    for j in range(n):
        m = float(arm.link_masses[j])
        links.append({"joint": arm.joint_names[j], "link": arm.link_names[j], "mass": m,
                      "nominal_mass": float(nominal.link_masses[j]), "volume": float(vol[j]),
                      "buoyant_mass": float(buoy[j]), "buoyancy": float(buoy[j] * g),
                      "net_weight": float((m - buoy[j]) * g), "added_mass_q0": float(MA[j, j]),
                      "added_mass_trace": float(trace[j])})
    mot = plant.motors
    d = spec_to_dict(spec)
    return {
        "scenario": spec.name,
        "arm": {"urdf": str(arm.urdf_path) if arm.urdf_path else d["arm"]["urdf"], "ee_frame": arm.ee_frame,
                "n": n, "joints": list(arm.joint_names), "links": list(arm.link_names),
                "mass_scale": d["arm"]["mass_scale"], "gravity": g},
        "links": links,
        "total": {"mass": float(sum(x["mass"] for x in links)), "buoyant_mass": float(buoy.sum()),
                  "net_weight": float(sum(x["net_weight"] for x in links))},
        "added_mass_diagonal_q0": _floats(np.diag(MA)),
        "bodies": bodies,
        "motors": {"L": _floats(mot.L), "R": _floats(mot.R), "Ke": _floats(mot.Ke), "Kme": _floats(mot.Kme),
                   "u_max": _floats(mot.u_max), "i_max": _floats(mot.i_max),
                   "time_constant": _floats(mot.time_constant)},
        "hydro": {**{k: d["hydro"][k] for k in ("enabled", "rho", "strips", "buoyancy", "added_mass", "drag")},
                  "current": d["hydro"]["current"],
                  "coefficients": {c["link"]: _coefficients(hp.for_link(c["link"])) for c in bodies}},
        "controllers": {label: d["controllers"][label]["type"] for label in spec.labels},
        "max_step": float(plant.max_step),
    }


def text(info: dict) -> str:
    """The tables of ``uvms-pin info`` (without ``--json``)."""
    a, h = info["arm"], info["hydro"]
    lines = [f"scenario {info['scenario']!r}: {a['n']} joints, URDF {a['urdf']}, end effector {a['ee_frame']!r}",
             f"water: {'rho = %g kg/m^3' % h['rho'] if h['enabled'] else 'none (arm in air)'}"
             + (f", buoyancy {'on' if h['buoyancy'] else 'off'}, added mass {'on' if h['added_mass'] else 'off'}, "
                f"drag {'on' if h['drag'] else 'off'} ({h['strips']} strips), current {h['current']['type']}"
                if h["enabled"] else ""), ""]
    head = ["joint", "link", "mass kg", "nominal kg", "volume m^3", "rho V kg", "net weight N", "M_A(q=0) jj",
            "tr A_i"]
    rows = [[x["joint"], x["link"], f"{x['mass']:.4g}", f"{x['nominal_mass']:.4g}", f"{x['volume']:.4e}",
             f"{x['buoyant_mass']:.4f}", f"{x['net_weight']:+.3f}", f"{x['added_mass_q0']:.4f}",
             f"{x['added_mass_trace']:.4f}"] for x in info["links"]]
    t = info["total"]
    rows.append(["total", "", f"{t['mass']:.4g}", "", "", f"{t['buoyant_mass']:.4f}", f"{t['net_weight']:+.3f}",
                 "", ""])
    lines += [format_table(head, rows, left=2),
              "", "net weight = (m - rho V) g, positive sinks; M_A(q=0) jj: joint-space added mass (kg m^2 or kg); "
                  "tr A_i: trace of the link's 6x6 added-mass matrix", ""]
    head = ["link", "joint", "length m", "diameter m", "volume m^3", "source"]
    rows = [[b["link"], b["joint"], f"{b['length']:.4g}", f"{b['diameter']:.4g}", f"{b['volume']:.4e}", b["source"]]
            for b in info["bodies"]]
    lines += ["hydrodynamic cylinders (source: urdf = the URDF's collision cylinder, given = in the scenario, "
              "fit = fitted to the link's collision geometry):", format_table(head, rows, left=2), ""]
    m = info["motors"]
    head = ["joint", "L_e H", "R_e Ohm", "K_e V s/rad", "K_me N m/A", "L/R s", "u_max V", "i_max A"]
    rows = [[a["joints"][j]] + [f"{m[k][j]:.4g}" for k in ("L", "R", "Ke", "Kme", "time_constant", "u_max", "i_max")]
            for j in range(a["n"])]
    lines += ["DC motors:", format_table(head, rows, left=2), ""]
    head = ["link", "Cdn", "Cdt", "Ca", "m_axial kg", "dn", "dt", "m' L kg"]
    rows = []
    for b in info["bodies"]:
        c = h["coefficients"][b["link"]]
        rows.append([b["link"], f"{c['Cdn']:g}", f"{c['Cdt']:g}", f"{c['Ca']:g}",
                     c["m_axial"] if isinstance(c["m_axial"], str) else f"{c['m_axial']:g}", f"{c['dn']:g}",
                     f"{c['dt']:g}", f"{b['transverse_added_mass']:.4f}"])
    lines += ["hydrodynamic coefficients (m' L: transverse added mass of the cylinder):",
              format_table(head, rows, left=2),
              "", "controllers: " + ", ".join(f"{k} ({v})" for k, v in info["controllers"].items()),
              f"largest stable RK4 step: {info['max_step']:.3g} s"]
    if "vehicle" in info:
        lines += [""] + _vehicle_text(info["vehicle"])
    return "\n".join(lines) + "\n"


def _vehicle_text(v: dict) -> list:
    """The vehicle's lines of ``uvms-pin info``."""
    ma = ", ".join(f"{x:.4g}" for x in v["added_mass_diagonal"])
    lines = [f"vehicle {v['name']!r} ({v['parameter_set']}): mass {v['mass']:.6g} kg, "
             f"W = m g = {v['weight']:.6g} N, B = {v['buoyancy']:.6g} N at rho = {v['rho']:g} kg/m^3, "
             f"g = {v['gravity']:g} m/s^2 (the set's {v['buoyancy_source']:.6g} N at rho {v['rho_source']:g}, "
             f"g {v['g_source']:g}, scaled), W - B = {v['net_weight']:+.4g} N (positive sinks)",
             f"  M_A diagonal (kg, kg, kg, kg m^2, kg m^2, kg m^2): {ma}",
             f"  box {' x '.join(f'{x:g}' for x in v['dimensions'])} m; arm mounted at {v['mount']['xyz']} m, "
             f"rpy {v['mount']['rpy']} rad; Munk term {'on' if v['munk'] else 'off'}; set-point "
             f"{v['setpoint']['xyz']} m, rpy {v['setpoint']['rpy']} rad; actuation {v['actuation']}"]
    head = ["thruster", "position m", "axis", "lag s", "f_min N", "f_max N"]
    rows = [[t["name"], ", ".join(f"{x:+.3f}" for x in t["position"]), ", ".join(f"{x:+.3f}" for x in t["axis"]),
             f"{t['time_constant']:g}", f"{t['f_min']:.4g}", f"{t['f_max']:.4g}"] for t in v["thrusters"]]
    if rows:
        lines += [f"  {len(rows)} thrusters (vehicle frame, FLU):", format_table(head, rows, left=1)]
    return lines


def command(args) -> int:
    """Print the model (tables, or JSON with ``--json``)."""
    info = model_info(load_spec(args))
    echo(json.dumps(info, indent=2) + "\n" if args.json else text(info))
    return EXIT_OK
