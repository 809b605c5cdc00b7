"""The report's text: the headline, metrics tables, the checks, the scenario and the provenance, as HTML.

Every function takes what the output directory recorded and returns an HTML fragment (a `str`), escaped.
Numbers are shown as recorded; JSON's ``null`` in a metric means "not settled".
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import PurePath
from typing import Any

import numpy as np

from smarthand.models.spatial import Hand
from smarthand.report.figures import CONTROLLER_LABELS
from smarthand.report.reading import OutputDirectory

__all__ = [
    "METRIC_HEADERS",
    "checks_html",
    "grasp_headline_html",
    "grasp_metrics_html",
    "grasp_plant_html",
    "headline_html",
    "metrics_html",
    "provenance_html",
    "public_arguments",
    "scenario_html",
    "summary_html",
]

#: Column headers of the metrics, with units (`smarthand.simulation.metrics.METRIC_NAMES`).
METRIC_HEADERS = {
    "overshoot_pct": "overshoot [%]",
    "settling_time_s": "settling [s]",
    "rms_error_rad": "RMS e [rad]",
    "iae_rad_s": "IAE [rad s]",
    "final_error_rad": "e(tf) [rad]",
    "peak_torque_Nm": "peak |tau| [N m]",
    "effort_N2m2s": "effort [N^2 m^2 s]",
}
#: An overshoot above this [%] is marked in the tables.
OVERSHOOT_MARK = 5.0


def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _num(value: Any, digits: int = 4, *, none: str = "n/a") -> str:
    if value is None:
        return none
    if isinstance(value, bool):
        return "yes" if value else "no"
    try:
        v = float(value)
    except (TypeError, ValueError):
        return _e(value)
    if math.isnan(v):
        return none
    if math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return f"{v:.{digits}g}"


def _label(controller: str) -> str:
    return CONTROLLER_LABELS.get(controller, controller)


def _table(head: Sequence[str], rows: Sequence[Sequence[str]], *, cls: str = "") -> str:
    """An HTML table; `head` is escaped here, the cells are HTML already."""
    out = [
        f'<div class="scroll"><table class="{cls}"><thead><tr>'
        + "".join(f"<th>{_e(h)}</th>" for h in head)
        + "</tr></thead><tbody>"
    ]
    out += ["<tr>" + "".join(f"<td>{c}</td>" for c in row) + "</tr>" for row in rows]
    return "".join(out) + "</tbody></table></div>"


def _max_finite(values: Sequence[Any]) -> float | None:
    vals = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    return max(vals) if vals else None


def _controllers(runs: Mapping[str, Any]) -> dict[str, list[str]]:
    """Run keys by controller, in the record's order."""
    out: dict[str, list[str]] = {}
    for key in runs:
        out.setdefault(key.rpartition("/")[0], []).append(key)
    return out


def headline_html(output: OutputDirectory) -> str:
    """What the study found, in one sentence per controller, from the recorded metrics (reproduce only).

    Parameters
    ----------
    output : OutputDirectory

    Returns
    -------
    str
        A list: each controller's largest overshoot over every joint [%], its slowest settling [s] and its
        largest RMS error [rad]; then the PID closed form's prediction and the warnings.
    """
    runs = output.record.get("runs", {})
    items = []
    for controller, keys in _controllers(runs).items():
        overs = [v for k in keys for v in runs[k].get("overshoot_pct", [])]
        settle = [v for k in keys for v in runs[k].get("settling_time_s", [])]
        rms = [v for k in keys for v in runs[k].get("rms_error_rad", [])]
        peak = _max_finite(overs)
        unsettled = any(v is None for v in settle)
        bad = peak is not None and peak > OVERSHOOT_MARK
        mark = ' class="bad"' if bad else ' class="good"'
        slowest = (
            "some joint never settles" if unsettled else f"every joint settles within {_num(_max_finite(settle))} s"
        )
        items.append(
            f"<li{mark}><b>{_e(_label(controller))}</b>: overshoot up to <b>{_num(peak)} %</b> "
            f"over {len(overs)} joints; {slowest} (2 % band); RMS error at most {_num(_max_finite(rms))} rad "
            f"({_e(', '.join(k.rpartition('/')[2] for k in keys))}).</li>"
        )
    if output.runs:
        e0 = max(float(np.abs(r.e[0]).max()) for r in output.runs.values())
        items.append(
            f"<li>Every run starts from its initial state, up to {np.degrees(e0):.3g} deg from the desired angles "
            "(e(0)): the first seconds are the transient from there, where the controllers differ.</li>"
        )
    pid = output.record.get("checks", {}).get("pid_closed_form")
    if isinstance(pid, dict) and "overshoot_pct" in pid:
        items.append(
            f"<li>PID closed form (perfect feedback linearization): predicted overshoot "
            f"<b>{_num(pid['overshoot_pct'], 6)} %</b> for every joint.</li>"
        )
    for w in output.record.get("warnings", []) or []:
        items.append(f'<li class="warn">warning: {_e(w)}</li>')
    return '<ul class="headline">' + "".join(items) + "</ul>"


def _contact_times(record: Mapping[str, Any]) -> dict[str, float | None]:
    """Per finger, when it first switched to contact [s] (None: never)."""
    out = {}
    for finger, switches in (record.get("switches") or {}).items():
        times = [s.get("t_s") for s in switches if isinstance(s, dict) and s.get("phase") == "contact"]
        out[finger] = times[0] if times else None
    return out


def grasp_headline_html(record: Mapping[str, Any]) -> str:
    """What the grasp found: held or not, the displacement after the support's removal, the grip and the balance.

    Parameters
    ----------
    record : mapping
        ``grasp.json``.

    Returns
    -------
    str
        A list: whether the object is held and how far it moved in the hold window [mm] (the criterion: at most
        1 mm); the grip set-point against the weight (the closed-form friction limit); the net force balance;
        when each finger touched and the deepest penetration.
    """
    args = record.get("arguments") or {}
    held = bool(record.get("held"))
    moved = record.get("max_displacement_m")
    mm = "n/a" if moved is None else f"{1e3 * float(moved):.3g}"
    slip = record.get("slip_m")
    recorded = record.get("object") if isinstance(record.get("object"), dict) else {}
    obj = _e(recorded.get("name") or args.get("object") or "object")
    verdict = "held" if held else "NOT held"
    items = [
        f'<li class="{"good" if held else "bad"}"><b>The {obj} is {verdict}</b>: it moved <b>{mm} mm</b> in the '
        f"{_num(record.get('hold_window_s'))} s after its support was removed at "
        f"{_num(record.get('release_time_s'))} s (held: at most 1 mm); it fell "
        f"{'n/a' if slip is None else f'{1e3 * float(slip):.3g}'} mm along gravity.</li>"
    ]
    grip, limit, weight = record.get("grip_force_N"), record.get("friction_limit_N"), record.get("weight_N")
    margin = ""
    if isinstance(limit, (int, float)) and isinstance(weight, (int, float)) and weight > 0:
        margin = f" (margin {limit / weight:.3g}: {'enough' if limit >= weight else 'too little'} to hold it)"
    forces = record.get("grip_forces_N")
    if isinstance(forces, dict) and forces:
        each = ", ".join(f"{_e(f)} {_num(v)}" for f, v in forces.items())
        grip_text = f"Grip set-points <b>{each} N</b>: the friction limit &mu; &middot; &Sigma; F<sub>i</sub>"
    else:  # a record from before the per-finger set-points
        fingers = len(record.get("switches") or {}) or 2
        grip_text = (
            f"Grip set-point <b>{_num(grip)} N</b> per finger: the friction limit &mu; &middot; {fingers} &middot; F"
        )
    items.append(f"<li>{grip_text} = {_num(limit)} N against the weight m g = {_num(weight)} N{margin}.</li>")
    balance = record.get("weight_balance")
    if balance is not None:
        ok = float(balance) <= 0.01
        items.append(
            f'<li class="{"good" if ok else "bad"}">Net force balance: the contact forces on the object balance its '
            f"weight to <b>{_num(balance, 3)}</b> (|F_net + m g| / m g, mean over the last 0.5 s of the hold; "
            "at most 0.01 required).</li>"
        )
    contacts = _contact_times(record)
    if contacts:
        when = ", ".join(
            f"{_e(f)} at {_num(t)} s" if t is not None else f"{_e(f)} never (a support, or no contact)"
            for f, t in contacts.items()
        )
        pen = record.get("peak_penetration_m")
        items.append(
            f"<li>Contact: {when}; deepest penetration {'n/a' if pen is None else f'{1e3 * float(pen):.3g}'} mm.</li>"
        )
    note = (record.get("mujoco") or {}).get("render_note")
    if note:
        items.append(f'<li class="warn">no picture: {_e(note)}</li>')
    return '<ul class="headline">' + "".join(items) + "</ul>"


#: The grasp record's scalars in its metrics table: key, label with unit, scale to that unit.
GRASP_METRICS = (
    ("held", "held (moved at most 1 mm)", None),
    ("max_displacement_m", "largest displacement after the support's removal [mm]", 1e3),
    ("slip_m", "fall along gravity after the removal [mm]", 1e3),
    ("weight_N", "weight m g [N]", 1.0),
    ("grip_force_N", "grip-force set-point of the finger pressing hardest [N]", 1.0),
    ("friction_limit_N", "friction limit mu sum F [N]", 1.0),
    ("weight_balance", "net force balance |F_net + m g| / m g", 1.0),
    ("release_time_s", "support removed at [s]", 1.0),
    ("hold_window_s", "hold window [s]", 1.0),
    ("peak_penetration_m", "peak penetration [mm]", 1e3),
    ("max_coupling_error_rad", "largest coupling residual [rad]", 1.0),
)


def grasp_metrics_html(record: Mapping[str, Any]) -> str:
    """A grasp's metrics: the record's scalars, each finger's contact time and peak torques.

    Parameters
    ----------
    record : mapping
        ``grasp.json``.

    Returns
    -------
    str
        Two tables: the grasp (units in the labels), then one row per finger and joint.
    """
    rows = []
    for key, label, scale in GRASP_METRICS:
        if key not in record:
            continue
        v = record[key]
        text = _num(v, 6) if scale is None or v is None else _num(float(v) * scale, 6)
        if key == "held":
            text = f'<span class="{"good" if v else "bad"}">{text}</span>'
        rows.append([_e(label), text])
    parts = [_table(["", "value"], rows, cls="metrics")]
    contacts = _contact_times(record)
    rows = []
    for finger, taus in (record.get("peak_torques_Nm") or {}).items():
        for j, tau in enumerate(taus):
            rows.append([_e(finger), f"q{j + 1}", _num(tau, 4), _num(contacts.get(finger)) if j == 0 else ""])
    if rows:
        parts.append(
            "<h3>Fingers</h3>" + _table(["finger", "joint", "peak |tau| [N m]", "contact at [s]"], rows, cls="metrics")
        )
    return "".join(parts)


def grasp_plant_html(record: Mapping[str, Any]) -> str:
    """The grasp's set-up and its plant: the object, the grip, the approach law and MuJoCo's settings.

    Parameters
    ----------
    record : mapping
        ``grasp.json``.

    Returns
    -------
    str
    """
    args = record.get("arguments") or {}
    obj = record.get("object")
    if isinstance(obj, dict) and obj:
        size = obj.get("size_m")
        rows = [
            ["object", _e(f"{obj.get('name', '?')} ({obj.get('shape', '?')})")],
            ["size [m]", _e(", ".join(_num(v) for v in size) if isinstance(size, list) else "?")],
            ["mass [kg]", _num(obj.get("mass_kg"))],
            ["friction coefficient", _num(obj.get("friction"))],
        ]
        position = obj.get("position_m")
        if isinstance(position, list):
            rows.append(["position in the hand frame [m]", _e(", ".join(_num(v) for v in position))])
    else:  # a record from before the object was recorded
        size = args.get("size")
        side = ((record.get("scenario") or {}).get("figures") or {}).get("object_side")
        rows = [
            ["object", _e(args.get("object", "?"))],
            ["edge or diameter [m]", _num(size) if size is not None else f"{_num(side)} (the scenario's square side)"],
            ["mass [kg]", _num(args.get("mass"))],
            ["friction coefficient", _num(args.get("friction"))],
        ]
    rows += [
        ["grasp", _e(args.get("grasp", "?"))],
        ["approach law", _e(_label(str(record.get("controller", args.get("controller", "?")))))],
        [
            "grip-force set-point [N]",
            _e(", ".join(f"{k} {_num(v)}" for k, v in (record.get("grip_forces_N") or {}).items()))
            or _num(record.get("grip_force_N")),
        ],
        ["simulated time [s]", _num(args.get("duration"))],
        ["phases", _e(", ".join(record.get("phases") or []))],
    ]
    parts = [
        "<h3>The grasp</h3><p>The object starts on a support (a weld) at its position; the fingers "
        "approach it, switch to the contact law on the measured normal force, and hold it after the support is "
        "removed. The scenario's horizon below is that of the paper's motion; the grasp ran for the simulated "
        "time here.</p>" + _table(["", "value"], rows)
    ]
    mujoco = record.get("mujoco")
    if isinstance(mujoco, dict):
        parts.append(
            "<h3>MuJoCo</h3>"
            + _table(
                ["", "value"],
                [[_e(k.replace("_", " ")), _num(v) if not isinstance(v, str) else _e(v)] for k, v in mujoco.items()],
            )
        )
    return "".join(parts)


def metrics_html(record: Mapping[str, Any]) -> str:
    """The metrics of every run, one row per run and joint (``metrics.json``'s ``runs``).

    Parameters
    ----------
    record : mapping
        ``metrics.json``.

    Returns
    -------
    str
        A table; overshoots above `OVERSHOOT_MARK` are marked, null settling times read "not settled".
    """
    rows = []
    for key, m in record.get("runs", {}).items():
        n = len(m.get("rms_error_rad", []))
        for j in range(n):
            cells = [_e(key), f"q{j + 1}"]
            for name in METRIC_HEADERS:
                v = (m.get(name) or [None] * n)[j]
                text = _num(v, none="not settled" if name == "settling_time_s" else "n/a")
                if name == "overshoot_pct" and v is not None and float(v) > OVERSHOOT_MARK:
                    text = f'<span class="bad">{text}</span>'
                cells.append(text)
            rows.append(cells)
    return _table(["run", "joint", *METRIC_HEADERS.values()], rows, cls="metrics")


def _matrix(m: Any) -> str:
    a = np.asarray(m, dtype=float)
    return "<br>".join("[" + ", ".join(_num(v, 4) for v in row) + "]" for row in np.atleast_2d(a))


def checks_html(record: Mapping[str, Any]) -> str:
    """The checks reproduce recorded: LQR weight definiteness, the Riccati solutions, the PID closed form,
    the hybrid runs against exact IK, and the engine.

    Parameters
    ----------
    record : mapping
        ``metrics.json``.

    Returns
    -------
    str
        Tables; an indefinite weight or a Riccati solution that is not positive semidefinite is marked.
    """
    checks = record.get("checks", {}) or {}
    parts = []
    weights = checks.get("weights", {})
    if weights:
        rows = []
        for finger, mats in weights.items():
            for name, d in mats.items():
                kind = d.get("definiteness", "")
                cls = "bad" if kind == "indefinite" else "good" if "definite" in kind else ""
                note = "the cost is not a sum of squares (the paper's indefinite Q)" if kind == "indefinite" else ""
                rows.append(
                    [
                        _e(finger),
                        _e(name),
                        f'<span class="{cls}">{_e(kind)}</span>',
                        _num(d.get("min_eigenvalue"), 6),
                        _e(note),
                    ]
                )
        parts.append(
            "<h3>LQR weights</h3>" + _table(["finger", "weight", "definiteness", "smallest eigenvalue", ""], rows)
        )
    riccati = checks.get("riccati", {})
    if riccati:
        rows = []
        for finger, d in riccati.items():
            psd = d.get("P_positive_semidefinite")
            rows.append(
                [
                    _e(finger),
                    _num(d.get("success")),
                    _num(d.get("max_asymmetry"), 3),
                    _num(d.get("min_eigenvalue_P"), 6),
                    f'<span class="{"good" if psd else "bad"}">{_num(psd)}</span>',
                ]
            )
        parts.append(
            "<h3>Differential Riccati equation</h3>"
            + _table(["finger", "solved", "max |P - P^T|", "smallest eigenvalue of P(t)", "P(t) >= 0"], rows)
        )
    pid = checks.get("pid_closed_form")
    if isinstance(pid, dict) and "poles_real" in pid:
        poles = ", ".join(
            f"{_num(a, 6)} {'+' if b >= 0 else '-'} {_num(abs(b), 6)}j"
            for a, b in zip(pid["poles_real"], pid["poles_imag"])
        )
        measured = [
            (k, _max_finite(m.get("overshoot_pct", [])))
            for k, m in record.get("runs", {}).items()
            if k.rpartition("/")[0] == "pid"
        ]
        rows = [
            ["closed-loop poles of each joint [1/s]", poles],
            ["predicted overshoot [%]", _num(pid.get("overshoot_pct"), 6)],
        ]
        rows += [[f"measured overshoot of {_e(k)}, largest joint [%]", _num(v, 6)] for k, v in measured]
        parts.append(
            "<h3>PID closed form</h3><p>With perfect feedback linearization every joint's error obeys "
            "e''' + kd e'' + kp e' + ki e = 0; its step response predicts the overshoot.</p>"
            + _table(["", "value"], rows)
        )
    hybrid = checks.get("hybrid_vs_exact_ik", {})
    if hybrid:
        rows = [
            [_e(k), _num(d.get("max_abs_q_des_difference_rad"), 3), _num(d.get("max_abs_q_difference_rad"), 3)]
            for k, d in hybrid.items()
        ]
        parts.append(
            "<h3>Hybrid ANFIS runs against the exact-IK LQR runs</h3>"
            + _table(["run", "max |q_d difference| [rad]", "max |q difference| [rad]"], rows)
        )
    engine = checks.get("engine")
    if isinstance(engine, dict):
        parts.append(
            "<h3>Engine</h3>"
            + _table(
                ["", "value"],
                [[_e(k.replace("_", " ")), _num(v) if not isinstance(v, str) else _e(v)] for k, v in engine.items()],
            )
        )
    warnings = record.get("warnings") or []
    if warnings:
        parts.append("<h3>Warnings</h3><ul>" + "".join(f'<li class="warn">{_e(w)}</li>' for w in warnings) + "</ul>")
    return "".join(parts) or "<p>No checks were recorded.</p>"


def _point(p: Any) -> str:
    return ", ".join(_num(v) for v in p)


def _deg_limits(limits: Any) -> str:
    return ", ".join(f"[{_num(a)}, {_num(b)}]" for a, b in limits)


def _hand_rows(hand: Hand, fingers: Mapping[str, Any]) -> list[list[str]]:
    """The fingers table of a hand: each chain's segments, masses, limits and mount, with its recorded path."""
    rows = []
    for finger, mount in zip(hand.fingers, hand.mounts):
        # segment lengths: joint origin to joint origin, then to the tip (the joints' placements)
        segments = [math.hypot(*j.xyz) for j in finger.joints[1:]] + [math.hypot(*finger.tip)]
        traj = (fingers.get(finger.name) or {}).get("trajectory", {})
        rows.append(
            [
                _e(finger.name),
                str(finger.n_joints),
                ", ".join(_num(v) for v in segments),
                ", ".join(_num(link.mass) for link in finger.links),
                _deg_limits(np.degrees(finger.limits_array)),
                f"({_point(mount.xyz)})",
                f"({_point(traj.get('start', []))}) → ({_point(traj.get('end', []))})",
                _e((fingers.get(finger.name) or {}).get("ik", "")),
            ]
        )
    return rows


def scenario_html(record: Mapping[str, Any], *, hand: Hand | None = None) -> str:
    """The scenario the command ran: the fingers and their motion, the controllers, the conditions, in full.

    Parameters
    ----------
    record : mapping
        A command's record, with its ``scenario`` entry (the merged scenario mapping, as run).
    hand : Hand, optional
        The scenario's hand, rebuilt from the record (``Scenario.hand``): its fingers' geometry, masses,
        limits and mounts are the preset's, not in the record's mapping, so they are read from it.

    Returns
    -------
    str
        A table per part, and the full mapping as JSON under a disclosure.
    """
    sc = record.get("scenario")
    if not isinstance(sc, dict):
        return "<p>The record holds no scenario.</p>"
    parts = []
    sim = sc.get("simulation", {})
    if hand is None:
        gravity = f"gravity {_num(sim.get('gravity'))} m/s<sup>2</sup> along -y"
    else:
        gravity = (
            f"gravity {_num(hand.g)} m/s<sup>2</sup> along the world's -z, ({_point(hand.gravity)}) "
            "m/s<sup>2</sup> in the hand frame"
        )
    parts.append(
        "<p>Horizon "
        + f"{_num(sim.get('t0'))}–{_num(sim.get('tf'))} s, outputs every {_num(sim.get('dt_out'))} s, "
        + f"{gravity}.</p>"
    )
    if hand is not None:
        preset = (sc.get("hand") or {}).get("preset", "")
        n = sum(f.n_joints for f in hand.fingers)
        parts.append(
            f"<h3>Hand</h3><p>Hand {_e(hand.name)}{f' (preset {_e(preset)})' if preset else ''}: "
            f"{len(hand.fingers)} fingers, {n} joints, mounted on the palm {_e(hand.palm.name)} (positions in "
            "the hand frame: x along the fingers, z out of the palm; fingertip paths in each finger's base "
            "frame).</p>"
            + _table(
                [
                    "finger",
                    "joints",
                    "segments [m]",
                    "masses [kg]",
                    "joint limits [deg]",
                    "mount [m]",
                    "fingertip path [m]",
                    "IK",
                ],
                _hand_rows(hand, sc.get("fingers") or {}),
            )
        )
    rows = []
    for name, f in (sc.get("fingers") or {}).items() if hand is None else ():
        traj = f.get("trajectory", {})
        rows.append(
            [
                _e(name),
                ", ".join(_num(v) for v in f.get("lengths", [])),
                ", ".join(_num(v) for v in f.get("masses", [])),
                ", ".join(_num(v) for v in f.get("inertias", [])),
                _deg_limits(f.get("joint_limits_deg", [])),
                f"({_point(traj.get('start', []))}) → ({_point(traj.get('end', []))})",
                _e(f.get("ik", "")),
            ]
        )
    if rows:
        parts.append(
            "<h3>Fingers</h3>"
            + _table(
                [
                    "finger",
                    "lengths [m]",
                    "masses [kg]",
                    "inertias [kg m^2]",
                    "joint limits [deg]",
                    "fingertip path [m]",
                    "IK",
                ],
                rows,
            )
        )
    ctrl = sc.get("controllers", {})
    rows = []
    if "pid" in ctrl:
        rows.append(["PID (outer loop)", ", ".join(f"{k} = {_num(v)}" for k, v in ctrl["pid"].items())])
    for finger, w in (ctrl.get("lqr") or {}).items():
        if isinstance(w, dict):
            for m in ("Q", "R", "F"):
                if m in w:
                    rows.append([f"LQR {_e(m)}, {_e(finger)}", f'<span class="matrix">{_matrix(w[m])}</span>'])
    if rows:
        compare = ", ".join(_e(_label(c)) for c in ctrl.get("compare", []))
        parts.append(f"<h3>Controllers</h3><p>Compared: {compare}.</p>" + _table(["", "value"], rows))
    cond = sc.get("conditions")
    if isinstance(cond, dict):
        rows = [
            [_e(part), ", ".join(f"{_e(k)} = {_num(v)}" for k, v in values.items())]
            for part, values in cond.items()
            if isinstance(values, dict)
        ]
        parts.append(
            "<h3>Conditions</h3><p>Model error, sensor noise, actuator limits, disturbance and sampled-data "
            "control (zero, or inf for a limit: ideal).</p>" + _table(["", "value"], rows)
        )
    text = json.dumps(sc, indent=1)
    parts.append(f"<details><summary>The full scenario (as recorded)</summary><pre>{_e(text)}</pre></details>")
    return "".join(parts)


def public_arguments(arguments: Mapping[str, Any]) -> dict[str, Any]:
    """A command line's arguments as a report may show them: a path only by its last part.

    Parameters
    ----------
    arguments : mapping
        The record's ``arguments``.

    Returns
    -------
    dict
        The same, with ``out``, ``config`` and every absolute path replaced by its file or directory name.
    """
    out = {}
    for k, v in arguments.items():
        if isinstance(v, str) and (k in ("out", "config", "model", "targets") or PurePath(v).is_absolute()):
            v = PurePath(v).name or v
        out[k] = v
    return out


def provenance_html(record: Mapping[str, Any], *, report_versions: Mapping[str, str] | None = None) -> str:
    """What produced the outputs: versions, platform, seeds and the command line (paths by their names only).

    Parameters
    ----------
    record : mapping
        A command's record.
    report_versions : mapping of str to str, optional
        Versions of what built the report (Plotly).

    Returns
    -------
    str
    """
    rows = [
        ["smarthand", _e(record.get("smarthand_version", "?"))],
        ["Python", _e(record.get("python", "?"))],
        ["platform", _e(record.get("platform", "?"))],
    ]
    deps = record.get("dependencies") or {}
    rows += [[_e(k), _e(v if v is not None else "not installed")] for k, v in deps.items()]
    parts = ["<h3>Versions</h3>" + _table(["", "version"], rows)]
    args = public_arguments(record.get("arguments") or {})
    if args:
        line = " ".join(f"{k}={json.dumps(v)}" for k, v in args.items())
        parts.append(f"<h3>Command line</h3><pre>{_e(line)}</pre>")
    seeds = record.get("seeds")
    if seeds:
        parts.append("<h3>Seeds</h3>" + _table(["", "seed"], [[_e(k), _e(v)] for k, v in seeds.items()]))
    if report_versions:
        parts.append(
            "<p>Report built by <code>smarthand.report</code> with "
            + ", ".join(f"{_e(k)} {_e(v)}" for k, v in report_versions.items())
            + ", from the recorded files alone (nothing simulated).</p>"
        )
    return "".join(parts)


def summary_html(rows: Sequence[Mapping[str, Any]]) -> str:
    """A study's ``summary.csv`` as a table (angles in rad as written; the column names carry the units).

    Parameters
    ----------
    rows : sequence of mapping
        The rows, column name to value.

    Returns
    -------
    str
    """
    if not rows:
        return "<p>No summary was recorded.</p>"
    head = list(rows[0])
    return _table(
        head,
        [[_num(r.get(h)) if not isinstance(r.get(h), str) else _e(r.get(h)) for h in head] for r in rows],
        cls="metrics",
    )
