"""An actuator-limited region of attraction: the largest sublevel set :math:`\\{V_2 \\le \\rho^*\\}` on which the
commanded wheel speeds of BC (or FABC, through its certified gain bounds) stay within the wheel-speed limit, as
claims the kernel checks.

Inside that set the saturation never acts, so the unsaturated proof applies (:math:`\\dot V_2 \\le 0`, Theorem 1 and
``derivations/04``): the set is forward invariant and every trajectory starting in it converges.  The paper's
"global" stability holds only for unbounded actuators; this is what survives a real limit.

**The bound chain** (every link a claim of :func:`region_proofs`; numbers exact rationals):

1. the signals over the run, :math:`|v_l(t)| \\le P_1`, :math:`|\\dot l(t)| \\le P_2`,
   :math:`|l(t)(\\omega_l(t) + \\dot\\alpha(t))| \\le P_3` for :math:`0 \\le t \\le D` (claims in :math:`t`; the
   bounds are found by sampling and rounded up, then checked);
2. each drift term, a signal times a sine or cosine, is bounded by the signal's bound (the derived drift terms of
   Eq. 17, :func:`toolkit.symbolic.laws.drift_terms`, are :math:`F_x = v_l\\cos\\lambda + \\dot l\\cos\\gamma -
   l(\\omega_l + \\dot\\alpha)\\sin\\gamma`, :math:`F_y = v_l\\sin\\lambda + \\dot l\\sin\\gamma +
   l(\\omega_l + \\dot\\alpha)\\cos\\gamma`: an identity claim);
3. on :math:`\\{V_2 \\le \\rho\\}`, :math:`|\\hat e_x|, |\\hat e_y| \\le E` and
   :math:`|\\hat e_\\theta| \\le E_\\theta` with :math:`E^2 \\ge 2\\rho`,
   :math:`E_\\theta^2 \\ge \\rho/\\kappa_4` (region claims);
4. for FABC, :math:`|\\kappa_1\\hat e_x| \\le \\kappa_{1,max}E` etc., with the gains in their output universes (the
   certified bounds of ``derivations/04``);
5. on that box, both commanded wheel speeds :math:`(v \\mp b\\omega)/r` with :math:`v = F_x + \\kappa_1\\hat e_x`,
   :math:`c\\,\\omega = F_y + \\kappa_2\\hat e_y + \\kappa_3\\hat e_\\theta` (Eq. 17) are within the limit (a claim on a
   box of the terms).

:math:`\\rho^*` is the largest :math:`\\rho` for which link 5 holds with the box of link 3:
:math:`\\max|r\\,w| = A_0 + A_1\\sqrt\\rho` in closed form, rounded down to 6 significant digits.  It is conservative:
the box holds the ellipsoid, the sines and cosines are bounded separately, and the worst signals are taken together.
The argument that the set is invariant is the continuous-time one; the sampled loop adds the condition of
:mod:`toolkit.analysis.sampled` (a sample time well below :math:`T_{max}`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import sympy as sp

from toolkit.core.errors import ToolkitValueError
from toolkit.sim.scenario import Scenario

__all__ = ["BasinSample", "Region", "region_of_attraction", "region_proofs", "sample_basin"]


@dataclass(frozen=True)
class Region:
    """:math:`\\rho^*` of one scenario and controller, with what it rests on."""

    scenario: str
    controller: str
    rho: sp.Rational
    """:math:`\\rho^*` (0: no region, the drift alone can exceed the limit)."""
    kappa4: sp.Rational
    """The weight of :math:`\\hat e_\\theta^2` in :math:`V_2`."""
    signal_bounds: tuple[sp.Rational, sp.Rational, sp.Rational]
    """:math:`(P_1, P_2, P_3)` over the followers."""
    gain_bounds: tuple[sp.Rational, sp.Rational, sp.Rational]
    """Upper bounds of :math:`\\kappa_1, \\kappa_2, \\kappa_3` (BC's gains, or FABC's output universes' ends)."""
    limit_rad_s: sp.Rational
    initial_v2: tuple[float, ...]
    """Each follower's :math:`V_2` at the first sample of the scenario's run."""

    @property
    def starts_inside(self) -> tuple[bool, ...]:
        return tuple(v <= float(self.rho) for v in self.initial_v2)


def _rational(x: float, up: bool, digits: int = 6) -> sp.Rational:
    """A rational with ``digits`` significant digits, >= x (``up``) or <= x; 0 for x <= 0.  (Every use is checked
    exactly afterwards: the bounds by the kernel's claims, rho* by the box's exact fit.)"""
    if x <= 0:
        return sp.Integer(0)
    e = math.floor(math.log10(x)) - digits + 1
    mantissa = math.ceil(x / 10.0**e) if up else math.floor(x / 10.0**e)
    return sp.Integer(mantissa) * sp.Rational(10) ** e


def _rational_up(x: float) -> sp.Rational:
    return _rational(x, up=True)


def _rational_down(x: float) -> sp.Rational:
    return _rational(x, up=False)


def _exact(x: float) -> sp.Rational:
    return sp.Rational(str(float(x)))


def _signals(scenario: Scenario) -> list[tuple[str, sp.Expr]]:
    """The three signal expressions of each follower whose magnitudes bound the drift terms."""
    lead = scenario.leader
    out = [("v_l", sp.sympify(lead.v))]
    for i, f in enumerate(scenario.followers):
        l, alpha = sp.sympify(f.l), sp.sympify(f.alpha)
        from toolkit.core.expressions import T as TIME

        out.append((f"followers[{i}]: ldot", sp.diff(l, TIME)))
        out.append((f"followers[{i}]: l (omega_l + alphadot)", l * (sp.sympify(lead.omega) + sp.diff(alpha, TIME))))
    return out


def _bound(expr: sp.Expr, duration: float) -> sp.Rational:
    """max |expr(t)| on a dense grid of [0, duration], with a margin, rounded up (the claims check it)."""
    from toolkit.core.expressions import T as TIME

    f = sp.lambdify(TIME, expr, modules="numpy")
    t = np.linspace(0.0, duration, 200_001)
    m = float(np.max(np.abs(np.broadcast_to(np.asarray(f(t), float), t.shape))))
    return _rational_up(m * (1 + 1e-6) + 1e-9)


def _gains(scenario: Scenario, kind: str) -> tuple[tuple[sp.Rational, sp.Rational, sp.Rational], sp.Rational]:
    ctl, c = scenario.controller, _exact(scenario.robot.c)
    if kind == "bc":
        if None in (ctl.k1, ctl.k2, ctl.k3):
            raise ToolkitValueError(f"{scenario.name}: controller.k1, k2, k3 are required for BC's region")
        k1, k2, k3 = (_exact(k) for k in (ctl.k1, ctl.k2, ctl.k3))
        return (k1, k2, k3), c * k3 / (2 * k2)  # Eq. (24)
    if kind == "fabc":
        if ctl.fuzzy is None:
            raise ToolkitValueError(f"{scenario.name}: [controller.fuzzy] is required for FABC's region")
        k1max, kmax = _exact(ctl.fuzzy.k1_max), _exact(ctl.fuzzy.k23_max)
        return (k1max, kmax, kmax), c / 2  # kappa_2 = kappa_3: kappa_4 = c/2 (derivations/04)
    raise ToolkitValueError(f"the region of attraction is built for bc and fabc, not {kind!r}")


def _limit(scenario: Scenario) -> sp.Rational:
    from toolkit.sim.validators import wheel_speed_limit

    lim = wheel_speed_limit(scenario)
    if lim is None:
        raise ToolkitValueError(f"{scenario.name}: robot.wheel_speed_limit_rad_s (or safety.wheel_speed_limit_rad_s) "
                                "is required: without a limit there is nothing to bound")
    return _exact(lim)


def _initial_v2(scenario: Scenario, kappa4: sp.Rational) -> tuple[float, ...]:
    import dataclasses

    from toolkit.sim.simulation import simulate

    T = scenario.controller.sample_time
    short = dataclasses.replace(scenario, simulation=dataclasses.replace(scenario.simulation, duration=T),
                                robot=dataclasses.replace(scenario.robot, wheel_speed_limit_rad_s=None))
    run = simulate(short, "bc")  # the errors at the first sample do not depend on the controller
    k4 = float(kappa4)
    return tuple(float((f["e_x"][0] ** 2 + f["e_y"][0] ** 2) / 2 + k4 * f["e_theta"][0] ** 2) for f in run.followers)


def _worst(P: tuple, K: tuple, E: sp.Expr, Eth: sp.Expr, b_over_c: sp.Expr) -> sp.Expr:
    """max |r w| over the box: (1 + b/c)(P1 + P2 + P3) + K1 E + (b/c)(K2 E + K3 E_theta)."""
    drift = sum(P, sp.Integer(0))
    return (1 + b_over_c) * drift + K[0] * E + b_over_c * (K[1] * E + K[2] * Eth)


def _box(rho: sp.Rational, kappa4: sp.Rational) -> tuple[sp.Rational, sp.Rational]:
    """Rationals E >= sqrt(2 rho), E_theta >= sqrt(rho / kappa4)."""
    E = _rational_up(math.sqrt(float(2 * rho)))
    Eth = _rational_up(math.sqrt(float(rho / kappa4)))
    while 2 * rho > E**2:
        E = E * sp.Rational(1000001, 1000000)
    while Eth**2 < rho / kappa4:
        Eth = Eth * sp.Rational(1000001, 1000000)
    return E, Eth


def region_of_attraction(scenario: Scenario, kind: str = "bc") -> Region:
    """:math:`\\rho^*` of ``scenario`` under ``kind`` (``"bc"`` or ``"fabc"``); the claims are :func:`region_proofs`."""
    limit = _limit(scenario)
    K, kappa4 = _gains(scenario, kind)
    rob = scenario.robot
    r, b, c = _exact(rob.wheel_radius), _exact(rob.half_axle), _exact(rob.c)
    D = scenario.simulation.duration
    sig = _signals(scenario)
    P1 = _bound(sig[0][1], D)
    P2 = max((_bound(e, D) for n, e in sig[1:] if n.endswith("ldot")), default=sp.Integer(0))
    P3 = max((_bound(e, D) for n, e in sig[1:] if not n.endswith("ldot")), default=sp.Integer(0))
    P = (P1, P2, P3)
    boc = b / c
    A0 = (1 + boc) * (P1 + P2 + P3)
    A1 = K[0] * sp.sqrt(2) + boc * (K[1] * sp.sqrt(2) + K[2] / sp.sqrt(kappa4))
    room = r * limit - A0
    rho = sp.Integer(0)
    if room > 0:
        rho = _rational_down(float((room / A1) ** 2))
        for _ in range(100):  # the rounded box must still fit: shrink until it does, exactly
            E, Eth = _box(rho, kappa4)
            if _worst(P, K, E, Eth, boc) <= r * limit:
                break
            rho = _rational_down(float(rho) * (1 - 1e-5))
    return Region(scenario.name, kind, rho, kappa4, P, K, limit, _initial_v2(scenario, kappa4))


def region_proofs(scenario: Scenario, region: Region) -> list:
    """The claims of the bound chain (the module docstring) for ``region``, as :class:`toolkit.proof.Proof` objects
    (one per link: each has its own symbols and bounds)."""
    from toolkit.core.expressions import T as TIME
    from toolkit.proof import Proof
    from toolkit.symbolic.error_dynamics import derive_error_dynamics
    from toolkit.symbolic.laws import drift_terms

    kind = region.controller
    pf = Proof(f"Actuator-limited region of attraction: {scenario.name}, {kind.upper()}",
               "toolkit/analysis/roa.py (the bound chain); Paper, Eq. (17), (19), (24)")
    rob = scenario.robot
    r, b, c = _exact(rob.wheel_radius), _exact(rob.half_axle), _exact(rob.c)
    P, K, rho, k4 = region.signal_bounds, region.gain_bounds, region.rho, region.kappa4
    proofs = [pf]
    if rho <= 0:
        pf.text(f"No region: the drift terms alone can reach the limit of {region.limit_rad_s} rad/s.")
        return proofs
    E, Eth = _box(rho, k4)
    D = sp.Rational(str(scenario.simulation.duration))
    # 1. the signals over the run
    (t,) = pf.states("t", bounds={"t": (0, D)})
    bounds = {"v_l": P[0]}
    for name, expr in _signals(scenario):
        B = P[0] if name == "v_l" else (P[1] if name.endswith("ldot") else P[2])
        bounds[name] = B
        pf.sign(f"|{name}| <= {B} for 0 <= t <= {D}", B**2 - sp.sympify(expr).xreplace({TIME: t}) ** 2,
                "positive semidefinite", states=[t])
    # 2. the drift terms and the products' bounds
    dyn = derive_error_dynamics()
    v = dyn.variables
    Fx, Fy = drift_terms(dyn)
    w = v.omega_l + v.alphadot
    pf.inputs(v.lam, v.gam, v.v_l, v.omega_l, v.l, v.ldot, v.alphadot)
    pf.parameters(v.c)
    pf.identity("the drift term F_x of Eq. (17)", Fx,
                v.v_l * sp.cos(v.lam) + v.ldot * sp.cos(v.gam) - v.l * w * sp.sin(v.gam))
    pf.identity("the drift term F_y of Eq. (17)", Fy,
                v.v_l * sp.sin(v.lam) + v.ldot * sp.sin(v.gam) + v.l * w * sp.cos(v.gam))
    # every product below is a bound B times sigma times C with |sigma|, |C| < 1 (s = B sigma): one lemma covers them
    prod = Proof("A product of two numbers of magnitude below 1", "toolkit/analysis/roa.py")
    (C,) = prod.states("C", bounds={"C": (-1, 1)})
    (sigma,) = prod.inputs("sigma", bounds={"sigma": (-1, 1)})
    prod.sign("|sigma C| <= 1 for |sigma|, |C| < 1: so |s cos| <= B for |s| <= B, and |kappa e| <= K E",
              1 - (sigma * C) ** 2, "positive semidefinite", states=[C])
    proofs.append(prod)
    # 3. the sublevel set inside a box
    ex, ey, eth = sp.symbols("e_x e_y e_theta", real=True)
    box = Proof(f"{{V2 <= {rho}}} inside the box |e_x|, |e_y| <= {E}, |e_theta| <= {Eth}", "toolkit/analysis/roa.py")
    bx, by, bth = box.states(ex, ey, eth)
    V2 = (bx**2 + by**2) / 2 + k4 * bth**2  # Eq. (19) with Eq. (24)
    for name, sym, half in (("e_x", bx, E), ("e_y", by, E), ("e_theta", bth, Eth)):
        box.sign(f"on V2 <= {rho}: |{name}| <= {half}", half**2 - sym**2, "positive semidefinite",
                 region=[rho >= V2])
    proofs.append(box)
    # 4 and 5. the wheels on the box of the terms
    wheel = Proof(f"The commanded wheels within {region.limit_rad_s} rad/s on the box", "toolkit/analysis/roa.py")
    names = "p_1 p_2 p_3 q_1 q_2 q_3 g_1 g_2 g_3"
    G = (K[0] * E, K[1] * E, K[2] * Eth)
    hw = {"p_1": P[0], "p_2": P[1], "p_3": P[2], "q_1": P[0], "q_2": P[1], "q_3": P[2],
          "g_1": G[0], "g_2": G[1], "g_3": G[2]}
    syms = wheel.states(names, bounds={k: (-h, h) for k, h in hw.items() if h > 0})
    p1, p2, p3, q1, q2, q3, g1, g2, g3 = syms
    vcmd = p1 + p2 - p3 + g1  # v = F_x + kappa_1 e_x (Eq. 17)
    cw = q1 + q2 + q3 + g2 + g3  # c omega = F_y + kappa_2 e_y + kappa_3 e_theta (Eq. 17)
    lim = r * region.limit_rad_s
    for sign_, side in ((-1, "left"), (1, "right")):
        wheel.sign(f"|{side} wheel| r <= {lim}: (v {'-' if sign_ < 0 else '+'} b omega)^2 <= (r limit)^2",
                   lim**2 - (vcmd + sign_ * b / c * cw) ** 2, "positive semidefinite")
    proofs.append(wheel)
    return proofs


@dataclass(frozen=True)
class BasinSample:
    """Runs from random starts: each start's :math:`V_2(0)`, whether a commanded wheel speed exceeded the limit,
    and whether the run converged: its final position error within the scenario's ``[sweep] success_band`` (as
    ``fabc sweep`` judges a run), or within 1 % of its first without one."""

    v2: np.ndarray
    exceeded: np.ndarray
    converged: np.ndarray


def sample_basin(scenario: Scenario, kind: str, region: Region, runs: int = 200, seed: int = 0,
                 spread: tuple[float, float] = (0.1, 1000.0), duration_s: float = 20.0) -> BasinSample:
    """The empirical side of :func:`region_of_attraction`: ``runs`` starts of follower 1 with errors in random
    directions and :math:`V_2(0)` log-uniform in ``spread`` times :math:`\\rho^*`, simulated with the saturation on
    (the compiled path, or the numpy engine without a C compiler; the scenario's sample time)."""
    import dataclasses

    from toolkit.codegen.c_code import BuildError, CompilerNotFoundError
    from toolkit.core.expressions import T as TIME
    from toolkit.sim.fastsim import simulate_compiled
    from toolkit.sim.simulation import desired_point_function, simulate
    from toolkit.sim.validators import commanded_wheel_speeds

    def run_of(sc: Scenario):
        try:
            return simulate_compiled(sc, kind)
        except (CompilerNotFoundError, BuildError):
            return simulate(sc, kind)

    if region.rho <= 0:
        raise ToolkitValueError(f"{scenario.name}: no certified region to compare with")
    rng = np.random.default_rng(seed)
    rho, k4 = float(region.rho), float(region.kappa4)
    lead, f = scenario.leader, scenario.followers[0]
    l0, a0 = float(sp.sympify(f.l).subs(TIME, 0)), float(sp.sympify(f.alpha).subs(TIME, 0))
    xd, yd = desired_point_function()(lead.x0, lead.y0, lead.theta0, l0, a0, scenario.robot.c)
    short = dataclasses.replace(scenario, simulation=dataclasses.replace(scenario.simulation, duration=duration_s))
    limit = float(region.limit_rad_s)
    band = scenario.sweep.success_band  # as fabc sweep judges a run; without one, 1 % of the run's first error
    v2s, over, conv = [], [], []
    for _ in range(runs):
        d = rng.normal(size=3)
        target = rho * math.exp(rng.uniform(math.log(spread[0]), math.log(spread[1])))
        s = math.sqrt(target / ((d[0] ** 2 + d[1] ** 2) / 2 + k4 * d[2] ** 2))
        ex, ey, eth = s * d
        eth = (eth + math.pi) % (2 * math.pi) - math.pi  # the toolkit's wrap, [-pi, pi)
        th = f.theta_d0 - eth
        x = float(xd) - (math.cos(th) * ex - math.sin(th) * ey)
        y = float(yd) - (math.sin(th) * ex + math.cos(th) * ey)
        sc = dataclasses.replace(short, followers=(dataclasses.replace(f, x0=x, y0=y, theta0=th),))
        run = run_of(sc).followers[0]
        cmd = np.maximum(*np.abs(commanded_wheel_speeds(run, scenario.robot)))
        pos = np.hypot(run["e_x"], run["e_y"])
        v2s.append((run["e_x"][0] ** 2 + run["e_y"][0] ** 2) / 2 + k4 * run["e_theta"][0] ** 2)
        over.append(bool(np.max(cmd) > limit * (1 + 1e-9)))
        conv.append(bool(pos[-1] <= band if band is not None else pos[-1] <= 0.01 * max(pos[0], 1e-12)))
    return BasinSample(np.array(v2s), np.array(over), np.array(conv))
