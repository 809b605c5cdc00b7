r"""A designed controller as portable C99 for a microcontroller: the header and source text, generated.

`export_c(scenario, finger_name, controller)` returns a `CExport`: the text of ``smarthand_<finger>.h``
and ``smarthand_<finger>.c`` and what they hold. The generated code

* computes the feedback-linearizing torque :math:`\tau = M(q)(\ddot q_d - u) + C(q, \dot q) + G(q)`
  (eq. 32), with :math:`M`, :math:`C + G` from the package's own Lagrangian derivation
  (`smarthand.dynamics.symbolic.derive_dynamics`), the finger's parameters and gravity folded in as
  numbers, sines and cosines of angle sums expanded into products of :math:`\cos q_k, \sin q_k` (as
  `smarthand.dynamics.codegen` does: ``2n`` trigonometric calls a step), common subexpressions
  eliminated (`sympy.cse`) and printed by SymPy's C99 printer;
* takes the outer-loop input :math:`u` (the commanded error acceleration, :math:`e = q_d - q`) from

  - ``pid``: :math:`u = -(K_P e + K_I z + K_D \dot e)` with the integral :math:`z` in the caller's state
    struct, advanced after use by :math:`z \leftarrow z + e\,dt` (the sampled-data integral the compiled
    engine integrates: the sampled error held over the control period);
  - ``lqr``: :math:`u = -K(t)[e; \dot e]` with :math:`K(t)` from a constant table over the horizon
    (`smarthand.export.gain_table`: nodes with :math:`K, \dot K, \ddot K`, quintic Hermite, order 5; outside
    :math:`[t_0, t_f]` the gain rests at its end value);
  - ``lqr_inf``, ``pd``: a constant gain :math:`u = -K[e; \dot e]`;

* has no dynamic memory, no mutable global state (file-scope data is ``static const``; everything that
  changes is in the caller-owned ``smarthand_<finger>_state``), and includes only ``<math.h>``.

The API (``<F>`` the finger's name in capitals, ``<f>`` as given; ``real`` is ``double``, or ``float`` in
the float32 variant)::

    #define SMARTHAND_<F>_N n
    void smarthand_<f>_init(smarthand_<f>_state *s);
    void smarthand_<f>_step(smarthand_<f>_state *s, real t, real dt, const real *q, const real *dq,
                            const real *q_des, const real *dq_des, const real *ddq_des, real *tau);

`export_c` takes a planar finger of a scenario (`smarthand.models.Finger`, the Lagrangian derivation);
`export_hand_c` a spatial finger of a hand preset (five-finger, anatomical: `smarthand.models.SpatialFinger`),
whose :math:`M` and :math:`b = C\dot q + G` come from the recursive Newton-Euler algorithm evaluated on
SymPy scalars (`smarthand.export.spatial_dynamics`), then eliminated and printed the same way.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version

import numpy as np

from smarthand._validation import SmarthandError
from smarthand.control.gains import lqr_infinite_gain, pd_gain
from smarthand.dynamics.codegen import dynamics_parameters
from smarthand.export.gain_table import gain_schedule_table, riccati_table
from smarthand.models.finger import Finger
from smarthand.models.scenario import Scenario

__all__ = ["C_CONTROLLERS", "PRECISIONS", "CExport", "OperationCount", "export_c", "export_hand_c"]

#: The controllers `export_c` can write.
C_CONTROLLERS = ("lqr", "lqr_inf", "pd", "pid")
#: The C floating-point types by precision name.
PRECISIONS = {"float64": "double", "float32": "float"}
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


@dataclass(frozen=True)
class OperationCount:
    """Floating-point operations of one controller step, counted in the generated code.

    Attributes
    ----------
    add : int
        Additions and subtractions.
    mul : int
        Multiplications.
    div : int
        Divisions.
    trig : int
        Calls of ``sin``/``cos`` (``sinf``/``cosf``).
    compare : int
        Comparisons of floating-point values (the table's interval search; at least one per step, counted
        for a step that stays in its interval).
    """

    add: int
    mul: int
    div: int
    trig: int
    compare: int

    @property
    def flops(self) -> int:
        """Additions, multiplications and divisions (``trig`` and ``compare`` not included)."""
        return self.add + self.mul + self.div

    def __add__(self, other: OperationCount) -> OperationCount:
        return OperationCount(*(a + b for a, b in zip(self._values(), other._values())))

    def _values(self) -> tuple[int, ...]:
        return (self.add, self.mul, self.div, self.trig, self.compare)


@dataclass(frozen=True)
class CExport:
    """The generated C of one controller of one finger, and what it holds.

    Attributes
    ----------
    finger : str
        The finger's name, as it appears in the C names (``smarthand_<finger>_step``).
    controller : str
        One of `C_CONTROLLERS`.
    precision : str
        ``"float64"`` or ``"float32"``.
    n : int
        Number of joints (``SMARTHAND_<FINGER>_N``).
    header_name, source_name : str
        ``smarthand_<finger>.h`` and ``.c``.
    header, source : str
        Their text.
    t0, tf : float
        The horizon the controller was designed for [s]; the LQR table covers it.
    table_nodes : int
        Nodes of the LQR gain table (0 for the other controllers).
    table_bytes : int
        Bytes of constant data of the table: its node times and :math:`K, \\dot K, \\ddot K` at each node.
    gain_tol : float or None
        The relative tolerance the table was thinned to (None: every node of the Riccati solver).
    interpolation : str
        How the gain is read between nodes (``"none"`` for a constant gain).
    state_fields : tuple of (str, str, int)
        The state struct's members in order: name, C type, length.
    operations : OperationCount
        Operations of one step.
    """

    finger: str
    controller: str
    precision: str
    n: int
    header_name: str
    source_name: str
    header: str
    source: str
    t0: float
    tf: float
    table_nodes: int
    table_bytes: int
    gain_tol: float | None
    interpolation: str
    state_fields: tuple
    operations: OperationCount


# --- numbers and expressions as C ---------------------------------------------------------------


def _literal(x: float, precision: str) -> str:
    """A C literal that reads back as `x` rounded to the precision (shortest round trip)."""
    x = float(x)
    if not np.isfinite(x):
        raise SmarthandError(f"a constant of the controller is not finite: {x!r}")
    if precision == "float32":
        text = str(np.float32(x))
        return (text if ("." in text or "e" in text) else text + ".0") + "f"
    text = repr(x)
    return text if ("." in text or "e" in text) else text + ".0"


def _array(values, precision: str, *, per_line: int = 4, indent: str = "    ") -> str:
    flat = [_literal(v, precision) for v in np.asarray(values, dtype=float).ravel()]
    rows = [", ".join(flat[i : i + per_line]) for i in range(0, len(flat), per_line)]
    return ",\n".join(indent + r for r in rows)


def _printer(precision: str):
    from sympy.codegen.ast import float32, float64, real
    from sympy.printing.c import C99CodePrinter

    class Printer(C99CodePrinter):
        """SymPy's C99 printer with floats written as their shortest round-trip literal."""

        def _print_Float(self, flt):
            return _literal(float(flt), precision)

    return Printer({"type_aliases": {real: float32 if precision == "float32" else float64}})


_BINARY = re.compile(r"(?<=[\w)\]])\s*([-+*/])\s*(?=[\w(.])")


def _count_text(expr_text: str) -> OperationCount:
    """Count binary + - * / and sin/cos calls in C expression text (unary minus is not counted)."""
    text = re.sub(r"\b\d+\.?\d*(?:[eE][-+]?\d+)?f?\b", "1", expr_text)  # a literal's exponent is no operation
    ops = _BINARY.findall(text)
    trig = len(re.findall(r"\b(?:sin|cos)f?\(", text))
    return OperationCount(
        add=ops.count("+") + ops.count("-"), mul=ops.count("*"), div=ops.count("/"), trig=trig, compare=0
    )


def _planar_expressions(finger: Finger, g: float):
    """``(M_upper, N, c, s, dq)`` of a planar finger from the Lagrangian derivation, its parameters as numbers."""
    import sympy as sp

    from smarthand.dynamics.codegen import _expand_angle_sums
    from smarthand.dynamics.symbolic import derive_dynamics

    n = finger.n_joints
    d = derive_dynamics(n)
    c = sp.symbols(f"cq1:{n + 1}", real=True)
    s = sp.symbols(f"sq1:{n + 1}", real=True)
    values = dict(zip(d.parameters, (sp.Float(float(v)) for v in dynamics_parameters(finger, g=g))))
    M = [d.M[i, j] for i in range(n) for j in range(i, n)]
    N = [d.C[i] + d.G[i] for i in range(n)]
    M, N = ([_expand_angle_sums(e, d.q, c, s).xreplace(values) for e in block] for block in (M, N))
    return M, N, c, s, d.dq


def _dynamics_body(M_upper, N, c, s, dq, precision: str) -> tuple[list[str], OperationCount]:
    """C statements filling ``M[n][n]`` and ``Nv[n]`` (= C + G) from ``q``, ``dq``; and their operations.

    `M_upper` (``M_ij``, ``i <= j``, row by row) and `N` are SymPy expressions in the symbols `c`, `s`
    (standing for ``cos q_k``, ``sin q_k``) and `dq`, with every constant a number.
    """
    import sympy as sp
    from sympy.codegen.rewriting import create_expand_pow_optimization

    n = len(c)
    upper = [(i, j) for i in range(n) for j in range(i, n)]
    exprs = [*M_upper, *N]
    replacements, reduced = sp.cse(exprs, symbols=sp.numbered_symbols("w"), optimizations="basic")
    expand_pow = create_expand_pow_optimization(4)
    printer = _printer(precision)
    real = PRECISIONS[precision]
    trig = ("sinf", "cosf") if precision == "float32" else ("sin", "cos")
    used = set().union(*(sp.sympify(e).free_symbols for e in exprs))
    lines = []
    ops = OperationCount(0, 0, 0, 0, 0)
    for k in range(n):
        lines.append(f"const {real} {c[k]} = {trig[1]}(q[{k}]);")
        lines.append(f"const {real} {s[k]} = {trig[0]}(q[{k}]);")
        ops = ops + OperationCount(0, 0, 0, 2, 0)
        if dq[k] in used:
            lines.append(f"const {real} {dq[k]} = dq[{k}];")
    for sym, expr in replacements:
        text = printer.doprint(expand_pow(expr))
        ops = ops + _count_text(text)
        lines.append(f"const {real} {sym} = {text};")
    for (i, j), expr in zip(upper, reduced[: len(upper)]):
        text = printer.doprint(expand_pow(sp.sympify(expr)))
        ops = ops + _count_text(text)
        lines.append(f"M[{i}][{j}] = {text};")
        if i != j:
            lines.append(f"M[{j}][{i}] = M[{i}][{j}];")
    for i, expr in enumerate(reduced[len(upper) :]):
        text = printer.doprint(expand_pow(sp.sympify(expr)))
        ops = ops + _count_text(text)
        lines.append(f"Nv[{i}] = {text};")
    unused = [str(sym) for sym in (*c, *s) if sym not in used]
    lines += [f"(void){name};" for name in unused]  # a joint angle a model does not depend on (e.g. q_1 of M)
    return lines, ops


@dataclass(frozen=True)
class _Design:
    """What the generator needs of one finger's controller, from a scenario or from a hand preset."""

    name: str
    finger: object  # Finger or SpatialFinger
    n: int
    t0: float
    tf: float
    pid: object  # PIDGains
    pd: object  # PIDGains
    weights: object  # LQRWeights, or an object with Q, R, F
    model_lines: tuple  # the header's description of the model
    dynamics: object  # callable () -> (M_upper, N, c, s, dq)
    scenario: Scenario | None  # the planar route's scenario (its memoised Riccati solution), else None


# --- the file texts -------------------------------------------------------------------------------


def _smarthand_version() -> str:
    try:
        return version("smarthand")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        return "unknown"


def _check_identifier(finger_name: str) -> None:
    if not _IDENTIFIER.match(finger_name):
        raise SmarthandError(
            f"`finger` must be a C identifier (letters, digits, underscores) to name the C functions, "
            f"got {finger_name!r}"
        )


def _check(scenario: Scenario, finger_name: str, controller: str, precision: str) -> None:
    if controller not in C_CONTROLLERS:
        raise SmarthandError(f"`controller` must be one of {list(C_CONTROLLERS)}, got {controller!r}")
    if precision not in PRECISIONS:
        raise SmarthandError(f"`precision` must be one of {list(PRECISIONS)}, got {precision!r}")
    if not isinstance(finger_name, str) or finger_name not in scenario.fingers:
        raise SmarthandError(f"`finger` must be one of {sorted(scenario.fingers)}, got {finger_name!r}")
    _check_identifier(finger_name)
    if not isinstance(scenario.fingers[finger_name].finger, Finger):
        raise SmarthandError(
            f"`finger` {finger_name!r} of the scenario is a spatial finger: export it from its hand preset "
            "(export_hand_c; the command line's --preset five-finger or anatomical)"
        )


def export_c(
    scenario: Scenario,
    finger_name: str,
    controller: str,
    *,
    precision: str = "float64",
    gain_tol: float | None = None,
) -> CExport:
    """Generate the C99 header and source of one controller of one finger of `scenario`.

    Parameters
    ----------
    scenario : Scenario
        Its finger's model, gravity, horizon ``[t0, tf]``, PID/PD gains and LQR weights are used.
    finger_name : str
        A key of ``scenario.fingers`` that is a C identifier.
    controller : {"pid", "lqr", "lqr_inf", "pd"}
    precision : {"float64", "float32"}
        ``double`` or ``float`` throughout (arguments, constants, arithmetic, ``sinf``/``cosf``).
    gain_tol : float, optional
        ``lqr`` only: thin the gain table to this relative tolerance
        (`smarthand.export.gain_table.thin_schedule`); None (default): every node of the Riccati solver,
        the schedule the compiled engine runs.

    Returns
    -------
    CExport

    Raises
    ------
    SmarthandError
        For an unknown controller or precision, a finger the scenario does not have or whose name is not a C
        identifier, a `gain_tol` with another controller than ``lqr`` or out of range, or a Riccati equation
        without a solution.

    Examples
    --------
    >>> import smarthand as sh
    >>> ex = export_c(sh.default_scenario(), "thumb", "pd")
    >>> ex.header_name, ex.n, "#define SMARTHAND_THUMB_N 2" in ex.header
    ('smarthand_thumb.h', 2, True)
    """
    _check(scenario, finger_name, controller, precision)
    finger = scenario.fingers[finger_name].finger
    g = scenario.gravity
    model = (
        f"lengths {', '.join(f'{v:.6g}' for v in finger.lengths)} m, masses "
        f"{', '.join(f'{v:.6g}' for v in finger.masses)} kg,",
        f"inertias {', '.join(f'{v:.6g}' for v in finger.inertias)} kg m^2, centres of mass "
        f"{', '.join(f'{v:.6g}' for v in finger.com)} m, gravity {g:.6g} m/s^2 along -y of the finger plane.",
    )
    design = _Design(
        name=finger_name,
        finger=finger,
        n=finger.n_joints,
        t0=float(scenario.t0),
        tf=float(scenario.tf),
        pid=scenario.pid,
        pd=scenario.pd,
        weights=scenario.lqr[finger_name],
        model_lines=(f"the planar finger {finger_name!r}", *model),
        dynamics=lambda: _planar_expressions(finger, g),
        scenario=scenario,
    )
    return _emit(design, controller, precision=precision, gain_tol=gain_tol)


def export_hand_c(
    preset: str,
    finger_name: str,
    controller: str,
    *,
    precision: str = "float64",
    gain_tol: float | None = None,
) -> CExport:
    """Generate the C99 of one controller of one spatial finger of a hand preset (five-finger, anatomical).

    The dynamics are the recursive Newton-Euler algorithm evaluated symbolically
    (`smarthand.export.spatial_dynamics`), with the hand's gravity in the finger's base frame
    (``Hand.finger_gravity``). The gains are the preset's (``FingerPreset``: ``pid``, ``Q``, ``R``, ``F``); a
    hand preset has no horizon and no PD gains, so the paper's are used (``default_scenario()``: ``[t0, tf]
    = [0, 20]`` s, ``pd``). The controller acts on all n joints; a coupling ``q = S theta`` lives in the
    desired motion the caller passes in.

    Parameters
    ----------
    preset : str
        One of `smarthand.models.hand_presets.HAND_PRESETS`.
    finger_name : str
        A finger of the preset's hand (a C identifier).
    controller : {"pid", "lqr", "lqr_inf", "pd"}
    precision : {"float64", "float32"}
    gain_tol : float, optional
        ``lqr`` only: thin the gain table to this relative tolerance (see `export_c`).

    Returns
    -------
    CExport

    Raises
    ------
    SmarthandError
        As `export_c`; `ScenarioError` for an unknown preset or finger.
    """
    from smarthand.export.spatial_dynamics import spatial_dynamics_expressions
    from smarthand.models.hand_presets import load_hand_preset
    from smarthand.models.scenario import LQRWeights
    from smarthand.models.scenario_files import default_scenario

    if controller not in C_CONTROLLERS:
        raise SmarthandError(f"`controller` must be one of {list(C_CONTROLLERS)}, got {controller!r}")
    if precision not in PRECISIONS:
        raise SmarthandError(f"`precision` must be one of {list(PRECISIONS)}, got {precision!r}")
    hp = load_hand_preset(preset)
    if not isinstance(finger_name, str) or finger_name not in hp.hand.finger_names:
        raise SmarthandError(f"`finger` must be one of {list(hp.hand.finger_names)}, got {finger_name!r}")
    _check_identifier(finger_name)
    finger = hp.hand.finger(finger_name)
    fp = hp.finger(finger_name)
    paper = default_scenario()
    g = np.asarray(hp.hand.finger_gravity(finger_name), dtype=float)
    design = _Design(
        name=finger_name,
        finger=finger,
        n=finger.n_joints,
        t0=float(paper.t0),
        tf=float(paper.tf),
        pid=fp.pid,
        pd=paper.pd,
        weights=LQRWeights(np.array(fp.Q), np.array(fp.R), np.array(fp.F)),
        model_lines=(
            f"the spatial finger {finger_name!r} of the hand preset {preset!r}",
            f"link masses {', '.join(f'{lk.mass:.6g}' for lk in finger.links)} kg (the full model: the preset),",
            f"gravity ({', '.join(f'{v:.6g}' for v in g)}) m/s^2 in the finger's base frame; horizon and PD gains",
            "the paper's (a hand preset has none).",
        ),
        dynamics=lambda: _spatial(spatial_dynamics_expressions(finger, g=g)),
        scenario=None,
    )
    return _emit(design, controller, precision=precision, gain_tol=gain_tol)


def _spatial(ex):
    return ex.M_upper, ex.b, ex.c, ex.s, ex.dq


def _emit(design: _Design, controller: str, *, precision: str, gain_tol: float | None) -> CExport:
    """The header and source of `controller` for `design`."""
    if gain_tol is not None and controller != "lqr":
        raise SmarthandError(f"`gain_tol` applies to the controller 'lqr' only, got it with {controller!r}")
    n = design.n
    f, F = design.name, design.name.upper()
    real = PRECISIONS[precision]
    size = 8 if precision == "float64" else 4
    lit = lambda x: _literal(x, precision)  # noqa: E731

    dyn, ops = _dynamics_body(*design.dynamics(), precision)
    # tau = M a + Nv: n^2 multiplications, n^2 additions
    ops = ops + OperationCount(n * n, n * n, 0, 0, 0)
    # e, de
    ops = ops + OperationCount(2 * n, 0, 0, 0, 0)
    consts: list[str] = []
    fields: list[tuple[str, str, int]] = []
    outer: list[str] = []
    table_nodes = table_bytes = 0
    interpolation = "none"
    law_doc: list[str] = []
    if controller == "pid":
        gains = design.pid
        kp, ki, kd = (np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in (gains.kp, gains.ki, gains.kd))
        for name, v, unit in (("KP", kp, "1/s^2"), ("KI", ki, "1/s^3"), ("KD", kd, "1/s")):
            consts.append(
                f"/* {name} [{unit}], per joint */\nstatic const {real} {name}[{n}] = {{\n{_array(v, precision)}\n}};"
            )
        fields.append(("z", real, n))
        outer += [
            "for (i = 0; i < N; ++i) {",
            "    const " + real + " u = -(KP[i] * e[i] + KI[i] * s->z[i] + KD[i] * de[i]);",
            "    a[i] = ddq_des[i] - u;",
            "}",
            "for (i = 0; i < N; ++i) {",
            "    s->z[i] += e[i] * dt; /* the integral for the next step: the error held over the period */",
            "}",
        ]
        # u: 3 mul, 2 add; a: 1 add; z: 1 mul, 1 add
        ops = ops + OperationCount(4 * n, 4 * n, 0, 0, 0)
        law_doc = [
            "u = -(KP e + KI z + KD de), z the integral of e = q_des - q [rad s], kept in the state;",
            "after the torque is computed, z += e dt (dt the control period: the sampled error held over it).",
        ]
    elif controller in ("lqr_inf", "pd"):
        K = _infinite_gain(design) if controller == "lqr_inf" else _pd_gain(design)
        consts.append(
            f"/* the gain K, shape ({n}, {2 * n}), row-major: u = -K [e; de] [1/s^2, 1/s] */\n"
            f"static const {real} K[{n}][{2 * n}] = {{\n"
            + ",\n".join("    {" + ", ".join(lit(v) for v in row) + "}" for row in K)
            + "\n};"
        )
        outer += _gain_product("K[i][j]", "K[i][N + j]", real)
        ops = ops + OperationCount(2 * n * n + n, 2 * n * n, 0, 0, 0)  # the dot products, then a = ddq - u
        law_doc = [
            "u = -K [e; de] with the constant gain K below"
            + (" (the infinite-time LQR, algebraic Riccati equation)." if controller == "lqr_inf" else " (PD)."),
        ]
    else:
        table = _table(design, gain_tol)
        t_nodes = table.t
        G = table.R_inv_Bt
        data = np.stack([G @ table.P, G @ table.dP, G @ table.ddP], axis=1)  # (m, 3, n, 2n)
        m = len(t_nodes)
        w = 2 * n * n
        table_nodes = m
        table_bytes = size * (m + m * 3 * w)
        interpolation = "quintic Hermite (order 5) of K, dK/dt, d2K/dt2 at the nodes"
        consts.append(
            f"/* node times [s], increasing, t_0 = t0 and t_{m - 1} = tf */\n"
            f"static const {real} T_NODES[{m}] = {{\n{_array(t_nodes, precision)}\n}};"
        )
        node_rows = []
        for k in range(m):
            parts = ["{" + ", ".join(lit(v) for v in data[k, r].ravel()) + "}" for r in range(3)]
            node_rows.append("    {" + ",\n     ".join(parts) + "}")
        consts.append(
            f"/* per node: K [1/s^2, 1/s], dK/dt [1/s^3, 1/s^2], d2K/dt2 [1/s^4, 1/s^3], each K row-major\n"
            f"   ({n} x {2 * n}: u = -K [e; de]) */\n"
            f"static const {real} K_NODES[{m}][3][{w}] = {{\n" + ",\n".join(node_rows) + "\n};"
        )
        fields.append(("k", "int", 1))
        outer += [f"{real} K[{w}];", f"smarthand_{f}_gain(&s->k, t, K);"]
        outer += _gain_product("K[i * 2 * N + j]", "K[i * 2 * N + N + j]", real)
        ops = ops + OperationCount(2 * n * n + n, 2 * n * n, 0, 0, 0)  # the dot products, then a = ddq - u
        # the interpolant as written: h and u = (t - t_k) / h (2 add, 1 div); per entry 15 add, 19 mul for the
        # coefficients and 5 add, 5 mul for Horner; 2 comparisons for the clamp, 2 for the interval search
        ops = ops + OperationCount(2 + 20 * w, 24 * w, 1, 0, 4)
        law_doc = [
            "u = -K(t) [e; de], K(t) the finite-time LQR gain (differential Riccati equation, eqs. 36-40) from",
            f"the constant table below: {m} nodes over [t0, tf], {interpolation};",
            "outside [t0, tf] the gain rests at its end value. The state keeps the table interval last used",
            "(a search hint: any value gives the same gain).",
        ]
    if not fields:
        fields.append(("unused", "int", 1))  # C99 has no empty struct

    F_N = f"SMARTHAND_{F}_N"
    ver = _smarthand_version()
    header = _header(f, F, n, real, precision, controller, design, fields, law_doc, ver)
    body = [
        f"/* smarthand_{f}.c: generated by smarthand {ver} (`smarthand export c`); do not edit. */",
        f"/* {controller} controller of finger {f!r} ({n} joints), {precision}; see smarthand_{f}.h. */",
        "",
        "#include <math.h>",
        "",
        f'#include "smarthand_{f}.h"',
        "",
        f"#define N {F_N}",
        "",
        *("\n".join(consts).split("\n")),
        "",
    ]
    if controller == "lqr":
        body += _gain_function(f, real, table_nodes, 2 * n * n)
    body += [
        f"void smarthand_{f}_init(smarthand_{f}_state *s)",
        "{",
        *(["    int i;"] if any(length > 1 for *_, length in fields) else []),
        *_init_lines(fields),
        "}",
        "",
        f"void smarthand_{f}_step(smarthand_{f}_state *s, {real} t, {real} dt, const {real} *q, const {real} *dq,",
        f"    const {real} *q_des, const {real} *dq_des, const {real} *ddq_des, {real} *tau)",
        "{",
        f"    {real} e[N], de[N], a[N], M[N][N], Nv[N];",
        "    int i, j;",
    ]
    if controller != "pid":
        body.append("    (void)dt;")
    if controller in ("lqr_inf", "pd"):
        body += ["    (void)s;", "    (void)t;"]
    if controller == "pid":
        body.append("    (void)t;")
    body += [
        "    for (i = 0; i < N; ++i) {",
        "        e[i] = q_des[i] - q[i];",
        "        de[i] = dq_des[i] - dq[i];",
        "    }",
        "    /* the outer loop: a = ddq_des - u */",
        *("    " + line for line in outer),
        f"    /* the model of finger {f!r}: M(q) [kg m^2] and Nv = C(q, dq) + G(q) [N m] */",
        "    {",
        *("        " + line for line in dyn),
        "    }",
        "    /* tau = M(q) a + C + G (eq. 32) */",
        "    for (i = 0; i < N; ++i) {",
        f"        {real} acc = Nv[i];",
        "        for (j = 0; j < N; ++j) {",
        "            acc += M[i][j] * a[j];",
        "        }",
        "        tau[i] = acc;",
        "    }",
        "}",
    ]
    source = "\n".join(body) + "\n"
    return CExport(
        finger=f,
        controller=controller,
        precision=precision,
        n=n,
        header_name=f"smarthand_{f}.h",
        source_name=f"smarthand_{f}.c",
        header=header,
        source=source,
        t0=design.t0,
        tf=design.tf,
        table_nodes=table_nodes,
        table_bytes=table_bytes,
        gain_tol=None if gain_tol is None else float(gain_tol),
        interpolation=interpolation,
        state_fields=tuple(fields),
        operations=ops,
    )


def _gain_product(k_e: str, k_de: str, real: str) -> list[str]:
    """C lines for ``u = -K [e; de]`` and ``a = ddq_des - u`` with the gain entries written as given."""
    return [
        "for (i = 0; i < N; ++i) {",
        f"    {real} u = 0;",
        "    for (j = 0; j < N; ++j) {",
        f"        u -= {k_e} * e[j] + {k_de} * de[j];",
        "    }",
        "    a[i] = ddq_des[i] - u;",
        "}",
    ]


def _gain_function(f: str, real: str, m: int, w: int) -> list[str]:
    """The table's interpolant, the package's quintic Hermite (`smarthand._hermite.quintic_hermite`) in C."""
    return [
        f"/* K(t) into K[{w}] (row-major n x 2n) from the table; *k: the interval last used (a hint). */",
        f"static void smarthand_{f}_gain(int *k, {real} t, {real} *K)",
        "{",
        f"    const int m = {m};",
        "    int i = *k, a, node;",
        f"    {real} h, u;",
        "    if (!(t >= T_NODES[0])) {",
        "        t = T_NODES[0];",
        "    }",
        "    if (t > T_NODES[m - 1]) {",
        "        t = T_NODES[m - 1];",
        "    }",
        "    if (i < 0 || i > m - 2) {",
        "        i = 0;",
        "    }",
        "    while (i < m - 2 && t > T_NODES[i + 1]) {",
        "        ++i;",
        "    }",
        "    while (i > 0 && t < T_NODES[i]) {",
        "        --i;",
        "    }",
        "    *k = i;",
        "    h = T_NODES[i + 1] - T_NODES[i];",
        "    u = (t - T_NODES[i]) / h;",
        "    node = u == 0 ? i : (u == 1 ? i + 1 : -1); /* at a node: its own values, exactly */",
        f"    for (a = 0; a < {w}; ++a) {{",
        "        if (node >= 0) {",
        "            K[a] = K_NODES[node][0][a];",
        "        } else {",
        f"            const {real} qa = K_NODES[i][0][a], va = h * K_NODES[i][1][a], aa = h * h * K_NODES[i][2][a];",
        f"            const {real} qb = K_NODES[i + 1][0][a], vb = h * K_NODES[i + 1][1][a];",
        f"            const {real} ab = h * h * K_NODES[i + 1][2][a];",
        f"            const {real} c2 = {_half(real)} * aa;",
        f"            const {real} c3 = {_n(10, real)} * (qb - qa) - {_n(6, real)} * va - {_n(4, real)} * vb"
        f" - {_n(1.5, real)} * aa + {_half(real)} * ab;",
        f"            const {real} c4 = {_n(15, real)} * (qa - qb) + {_n(8, real)} * va + {_n(7, real)} * vb"
        f" + {_n(1.5, real)} * aa - ab;",
        f"            const {real} c5 = {_n(6, real)} * (qb - qa) - {_n(3, real)} * (va + vb)"
        f" - {_half(real)} * (aa - ab);",
        "            K[a] = qa + u * (va + u * (c2 + u * (c3 + u * (c4 + u * c5))));",
        "        }",
        "    }",
        "}",
        "",
    ]


def _n(x: float, real: str) -> str:
    return _literal(x, "float32" if real == "float" else "float64")


def _half(real: str) -> str:
    return _n(0.5, real)


def _init_lines(fields) -> list[str]:
    lines = []
    for name, _ctype, length in fields:
        if length == 1:
            lines.append(f"    s->{name} = 0;")
        else:
            lines += [f"    for (i = 0; i < {length}; ++i) {{", f"        s->{name}[i] = 0;", "    }"]
    return lines


def _infinite_gain(design: _Design):
    """:math:`K = R^{-1}B^TP` from the algebraic Riccati equation (as `smarthand.control.gains.lqr_infinite_gain`)."""
    if design.scenario is not None:
        return lqr_infinite_gain(design.scenario, design.name)
    from scipy.linalg import solve_continuous_are

    from smarthand.control.linearization import error_dynamics

    A, B = error_dynamics(design.n)
    w = design.weights
    try:
        P = solve_continuous_are(A, B, w.Q, w.R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SmarthandError(
            f"the algebraic Riccati equation of finger {design.name!r} has no solution: {exc}"
        ) from None
    return np.linalg.solve(w.R, B.T @ P)


def _pd_gain(design: _Design):
    """``[kp I, kd I]`` (as `smarthand.control.gains.pd_gain`)."""
    if design.scenario is not None:
        return pd_gain(design.scenario, design.name)
    n = design.n
    return np.hstack([design.pd.kp * np.eye(n), design.pd.kd * np.eye(n)])


def _table(design: _Design, gain_tol):
    if design.scenario is not None:
        return gain_schedule_table(design.scenario, design.name, tol=gain_tol)
    w = design.weights
    return riccati_table(design.n, w.Q, w.R, w.F, design.t0, design.tf, tol=gain_tol)


def _header(f, F, n, real, precision, controller, design, fields, law_doc, ver) -> str:
    members = []
    for name, ctype, length in fields:
        what = {
            "z": "integral of the error e = q_des - q [rad s], one per joint",
            "k": "the gain table's interval last used (a search hint)",
            "unused": "no state: this law is static (C99 has no empty struct)",
        }[name]
        members.append(f"    {ctype} {name}{f'[{length}]' if length > 1 else ''}; /* {what} */")
    lines = [
        f"/* smarthand_{f}.h: generated by smarthand {ver} (`smarthand export c`); do not edit. */",
        "/*",
        f" * The {controller} controller of {design.model_lines[0]} ({n} joints), in {precision} ({real}).",
        " *",
        " * Computed torque (eq. 32): tau = M(q) (ddq_des - u) + C(q, dq) + G(q), with the finger's model:",
        *(f" *   {line}" for line in design.model_lines[1:]),
        " * The outer loop, on the error e = q_des - q and its rate de = dq_des - dq:",
        *(f" *   {line}" for line in law_doc),
        " *",
        " * Units SI: t, dt [s]; q, q_des [rad]; dq, dq_des [rad/s]; ddq_des [rad/s^2]; tau [N m].",
        f" * Arrays: each of q, dq, q_des, dq_des, ddq_des, tau has SMARTHAND_{F}_N entries, joint 1 (proximal)",
        (
            " * first; joint k's angle is measured from link k - 1 (planar chain, angles add). tau is written only."
            if isinstance(design.finger, Finger)
            else " * first; joint k turns link k about its axis relative to link k - 1 (the preset's chain, in the"
            "\n * order of smarthand.models.SpatialFinger.joints). tau is written only."
        ),
        f" * Valid time range: the controller was designed for t in [SMARTHAND_{F}_T0, SMARTHAND_{F}_TF].",
        " * No dynamic memory, no global state: everything that changes is in the caller's state struct;",
        " * call smarthand_<finger>_init once, then smarthand_<finger>_step once per control period.",
        " */",
        f"#ifndef SMARTHAND_{F}_H",
        f"#define SMARTHAND_{F}_H",
        "",
        "#ifdef __cplusplus",
        'extern "C" {',
        "#endif",
        "",
        "/* number of joints */",
        f"#define SMARTHAND_{F}_N {n}",
        "/* the horizon the controller was designed for [s] */",
        f"#define SMARTHAND_{F}_T0 {_literal(design.t0, precision)}",
        f"#define SMARTHAND_{F}_TF {_literal(design.tf, precision)}",
        "",
        "/* the controller's state, owned by the caller */",
        "typedef struct {",
        *members,
        f"}} smarthand_{f}_state;",
        "",
        "/* Set the state for a new motion (zero integral, table at its start). */",
        f"void smarthand_{f}_init(smarthand_{f}_state *s);",
        "",
        "/* One control step: the torque tau at time t from the measured q, dq and the desired motion.",
        "   dt is the control period [s] (the PID integrates the error over it; the other laws ignore it). */",
        f"void smarthand_{f}_step(smarthand_{f}_state *s, {real} t, {real} dt, const {real} *q, const {real} *dq,",
        f"    const {real} *q_des, const {real} *dq_des, const {real} *ddq_des, {real} *tau);",
        "",
        "#ifdef __cplusplus",
        "}",
        "#endif",
        "",
        f"#endif /* SMARTHAND_{F}_H */",
    ]
    return "\n".join(lines) + "\n"
