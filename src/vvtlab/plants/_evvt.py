"""Electric VVT (planetary gear) physics model, thesis §4.2-4.4.

Two plants whose command is the *commanded motor speed* (rpm, the thesis's
"units"), both with the cam phase (°CA) as output:

* :class:`EVVTModel` -- the nonlinear physics model: planetary kinematics
  (4.1)-(4.5)/(4.31), gear and motor dynamics with load (4.20)-(4.27)
  reduced to the first-order blocks (4.28)-(4.29), the motor's local PI speed
  governor (4.30), and the four-cylinder cam torque of Fig. 4-5
  (:class:`CamTorque`), integrated exactly over fixed fine steps with the
  cam torque held at its mid-step value.
* :class:`EVVTLinear` -- the linear design model (4.35), integrated exactly;
  :func:`evvt_linear_model` returns it as a ``control.StateSpace``.

The plants import nothing but numpy/scipy/control (plants may import only
``signals`` and ``io``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import control
import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from vvtlab._stepping import cam_torque, evvt_model_substeps
from vvtlab._validate import check_integer, check_number

__all__ = ["CamTorque", "EVVTLinear", "EVVTModel", "evvt_linear_model"]

GovernorFeedback = Literal["shaft", "electrical"]
_FEEDBACKS: tuple[str, ...] = ("shaft", "electrical")


def _finite(value: object, name: str, func: str, *, positive: bool = False,
            nonneg: bool = False) -> float:
    """``vvtlab._validate.check_number`` with a ``func: name`` prefix."""
    if positive:
        return check_number(value, f"{func}: {name}", lo=0.0, lo_open=True,
                            what="a positive number")
    if nonneg:
        return check_number(value, f"{func}: {name}", lo=0.0, what="a non-negative number")
    return check_number(value, f"{func}: {name}")


@dataclass(frozen=True)
class CamTorque:
    """Four-cylinder camshaft load torque (thesis §4.3.1, Fig. 4-5).

    Each cylinder contributes a constant friction load plus, during its
    valve-lift window, a sinusoid (cam profile) and a step (valve-spring
    preload) whose sign follows the sinusoid's: the spring resists the cam
    while the valve opens and drives it while the valve closes.  The
    cylinders are ``spacing`` crank degrees apart (180° for four cylinders
    in one 720° engine cycle).

    Parameters
    ----------
    friction : float
        Constant friction load per cylinder, N·m (camshaft side).  Default
        0.5 N·m per cylinder, 2 N·m for the camshaft: camshaft bearing and
        follower friction of a passenger-car camshaft is a few N·m.
    profile : float
        Amplitude of the cam-profile sinusoid per cylinder, N·m.  Default 6 N·m
        (peak spring force ~0.5 kN for two valves times a peak cam lever
        ``dh/dθ`` of ~13 mm/rad).
    preload : float
        Valve-spring preload step per cylinder, N·m.  Default 2 N·m.
    lift_duration : float
        Length of one valve-lift window in crank degrees, in (0, 720).
        Default 240 °CA.
    n_cylinders : int
        Number of cylinders, default 4.
    spacing : float
        Crank angle between the cylinders' lift windows, °CA; default 180.

    Notes
    -----
    With ``φ`` the crank angle since the lift window of cylinder ``i``
    opened (mod 720) and ``L`` the window length, cylinder ``i`` loads the
    camshaft with::

        T_i = friction + [profile sin(2 pi φ/L) + preload sign(sin(2 pi φ/L))]
              for 0 <= φ < L, else friction.

    The mean over an engine cycle is ``n_cylinders * friction`` (the lift
    terms average to zero).  The thesis gives neither Table 4-1 nor
    Fig. 4-5's numbers; the defaults are plausible magnitudes, and
    ``docs/plants.md`` shows how Table 4-2's reproduction depends on them.
    """

    friction: float = 0.5
    profile: float = 6.0
    preload: float = 2.0
    lift_duration: float = 240.0
    n_cylinders: int = 4
    spacing: float = 180.0

    def __post_init__(self) -> None:
        _finite(self.friction, "friction", "CamTorque")
        _finite(self.profile, "profile", "CamTorque")
        _finite(self.preload, "preload", "CamTorque")
        lift = _finite(self.lift_duration, "lift_duration", "CamTorque", positive=True)
        if lift >= 720.0:
            raise ValueError(f"CamTorque: lift_duration must be in (0, 720) °CA, got {lift!r}")
        check_integer(self.n_cylinders, "CamTorque: n_cylinders", lo=1)
        _finite(self.spacing, "spacing", "CamTorque", nonneg=True)

    @property
    def mean(self) -> float:
        """Cycle-mean torque, N·m (``n_cylinders * friction``)."""
        return self.n_cylinders * float(self.friction)

    def __call__(self, crank_angle: float) -> float:
        """Total torque, N·m, at ``crank_angle`` (°CA of the valve events)."""
        return cam_torque(crank_angle, self.n_cylinders, self.friction, self.profile,
                          self.preload, self.lift_duration, self.spacing)

    def evaluate(self, crank_angle: NDArray[np.float64]) -> NDArray[np.float64]:
        """Vectorised :meth:`__call__`: torque (N·m) for an array of angles (°CA)."""
        a = np.asarray(crank_angle, dtype=float)
        total = np.full(a.shape, self.n_cylinders * float(self.friction))
        for i in range(self.n_cylinders):
            phi = np.mod(a - i * self.spacing, 720.0)
            s = np.sin(2.0 * np.pi * phi / self.lift_duration)
            inside = phi < self.lift_duration
            total += np.where(inside, self.profile * s + self.preload * np.sign(s), 0.0)
        return total


NO_CAM_TORQUE = CamTorque(friction=0.0, profile=0.0, preload=0.0)


class EVVTModel:
    """Nonlinear electric (planetary gear) VVT physics model, thesis §4.2-4.4.

    Input: commanded motor (carrier) speed ``u``, rpm.  Output: cam phase
    ``Φ``, °CA.  Satisfies :class:`~vvtlab.plants.Plant`.

    Parameters
    ----------
    cam_torque : CamTorque or None
        Camshaft load; ``None`` gives the default :class:`CamTorque`; pass
        ``CamTorque(0, 0, 0)`` for no load (then the model equals (4.35)).
    governor_feedback : {"shaft", "electrical"}
        What the motor's local PI governor measures.  ``"shaft"`` (default):
        the actual motor speed, load effect included, so the governor's
        integral rejects the mean cam torque -- a real speed governor does
        this.  ``"electrical"``: only the voltage-driven part ``G_e E_a``, so
        the cam torque bypasses the governor exactly as in the design model
        (4.35).  Both are identical from ``u`` to ``Φ``.
    kinematic_gain : float
        ``2 (n_s + n_r) / n_s`` of (4.5); 6 with Table 4-1's teeth
        (``n_r = 2 n_s``), eq. (4.31).  °CA/s per rpm of speed difference.
    ge_gain, gm_gain, time_constant : float
        (4.28)-(4.29): ``G_e = ge_gain / (time_constant s + 1)`` (rpm/V),
        ``G_m = gm_gain / (time_constant s + 1)`` (rpm/(N·m)); defaults 45,
        -5, 0.2 s.  ``gm_gain`` already contains the gear factor ``k`` of
        (4.21) (see (4.27)).
    pi_zero : float
        Local PI (4.30) ``K_motor = (s + pi_zero)/s``; default 0.1 rad/s.
    motor_speed_range : (float, float)
        Command saturation, rpm (``input_limits``); default (0, 6000).
    phase_range : (float, float) or None
        Mechanical stops, °CA; ``None`` (default): none, as in the thesis's
        simulation.  At a stop the phase is held while the speed difference
        pushes into it.
    fine_step : float
        Largest internal step, s; default 2.5e-4 (60 steps per cam torque
        period at 2000 rpm).  Each step is exact (matrix exponential) with the
        cam torque held at its mid-step value.

    Raises
    ------
    ValueError, TypeError
        For a bad parameter (the message names it).

    Notes
    -----
    States (plain floats): ``Φ`` (°CA), ``ω_e`` (rpm, speed produced by the
    armature voltage), ``z`` (governor integral, rpm·s), ``ω_T`` (rpm, speed
    change caused by the cam torque), and the crank angle ``θ`` (°CA)::

        τ ω_e' = -ω_e + K_e E_a,    E_a = (u - ω_meas) + a z,   z' = u - ω_meas
        τ ω_T' = -ω_T + K_m T_cam(θ + Φ)
        Φ'     = g (ω_e + ω_T - rpm/2)                         (4.31)
        θ'     = 6 rpm                                          (°CA/s)

    with ``ω_meas = ω_e + ω_T`` ("shaft") or ``ω_e`` ("electrical"); the ring
    (pulley) turns at half engine speed.  In deviation variables and with
    ``x = (Φ/6, ω_e/225, z, -ω_T/25)`` this is exactly (4.35) for
    "electrical".  ``reset`` starts at the equilibrium of the held command
    ``u = rpm/2`` under the mean cam torque (for "electrical" the mean torque
    then still drives the phase; the outer loop must correct it).

    Units: the thesis uses Φ in °CA and speeds in rpm with the factor 6 of
    (4.31) and feedforward gain 1/6 (4.32); we keep that (1 rpm of speed
    difference moves the phase 6 °CA/s).

    References
    ----------
    Z. Ren, *System Identification and Control Design for IC Engine VVT
    Systems*, PhD thesis, ch. 4, eq. (4.1)-(4.35), Fig. 4-5.

    Examples
    --------
    >>> p = EVVTModel(cam_torque=CamTorque(0.0, 0.0, 0.0))
    >>> p.reset(rng=np.random.default_rng(0), rpm=1500.0)
    >>> p.advance(np.array([760.0]), 0.0, 1.0, 1500.0)   # 10 rpm above the ring
    >>> round(float(p.phase()[0]))                       # ≈ 6 * 10 * (1 s - lag)
    59
    """

    n_inputs = 1
    n_outputs = 1

    def __init__(self, *, cam_torque: CamTorque | None = None,
                 governor_feedback: GovernorFeedback = "shaft",
                 kinematic_gain: float = 6.0, ge_gain: float = 45.0, gm_gain: float = -5.0,
                 time_constant: float = 0.2, pi_zero: float = 0.1,
                 motor_speed_range: tuple[float, float] = (0.0, 6000.0),
                 phase_range: tuple[float, float] | None = None,
                 fine_step: float = 2.5e-4) -> None:
        f = "EVVTModel"
        if cam_torque is None:
            cam_torque = CamTorque()
        if not isinstance(cam_torque, CamTorque):
            raise TypeError(f"{f}: cam_torque must be a CamTorque or None, "
                            f"got {type(cam_torque).__name__}")
        if governor_feedback not in _FEEDBACKS:
            raise ValueError(f"{f}: governor_feedback must be one of {_FEEDBACKS}, "
                             f"got {governor_feedback!r}")
        self.cam_torque = cam_torque
        self.governor_feedback: GovernorFeedback = governor_feedback
        self.kinematic_gain = _finite(kinematic_gain, "kinematic_gain", f, positive=True)
        self.ge_gain = _finite(ge_gain, "ge_gain", f, positive=True)
        self.gm_gain = _finite(gm_gain, "gm_gain", f)
        self.time_constant = _finite(time_constant, "time_constant", f, positive=True)
        self.pi_zero = _finite(pi_zero, "pi_zero", f, nonneg=True)
        self.fine_step = _finite(fine_step, "fine_step", f, positive=True)
        lo, hi = _pair(motor_speed_range, "motor_speed_range", f)
        self.input_limits = (np.array([lo]), np.array([hi]))
        self.phase_range = None if phase_range is None else _pair(phase_range, "phase_range", f)
        self._shaft = governor_feedback == "shaft"
        self._x = [0.0, 0.0, 0.0, 0.0, 0.0]   # phi, w_e, z, w_T, theta
        self._rpm = 0.0
        self._cache: dict[float, tuple[float, ...]] = {}

    # -- Plant protocol ---------------------------------------------------------
    def reset(self, *, rng: np.random.Generator | None = None, rpm: float,
              phase: NDArray[np.float64] | None = None) -> None:
        """Start at the equilibrium for ``u = rpm/2`` (see Notes), phase
        ``phase`` (°CA, default 0 or the lower stop), crank angle 0."""
        rpm = _finite(rpm, "rpm", "EVVTModel.reset", positive=True)
        phi0 = 0.0 if phase is None else float(np.asarray(phase, dtype=float).reshape(-1)[0])
        if not math.isfinite(phi0):
            raise ValueError(f"EVVTModel.reset: phase must be finite, got {phase!r}")
        if self.phase_range is not None:
            if phase is None:
                phi0 = self.phase_range[0]
            phi0 = min(max(phi0, self.phase_range[0]), self.phase_range[1])
        ring = rpm / 2.0
        w_t = self.gm_gain * self.cam_torque.mean
        w_e = ring - w_t if self._shaft else ring
        # equilibrium: E_a = w_e / K_e supplied by the integral term a z
        z = (w_e / self.ge_gain) / self.pi_zero if self.pi_zero > 0 else 0.0
        self._x = [phi0, w_e, z, w_t, 0.0]
        self._rpm = rpm

    def advance(self, u: NDArray[np.float64], t0: float, t1: float, rpm: float) -> None:
        """Integrate over ``[t0, t1]`` with the command ``u`` (rpm) held.

        Exact (matrix exponential) over fine steps of at most ``fine_step``
        with the cam torque held at its mid-step value; one exact step when
        the cam torque is constant."""
        h_total = float(t1) - float(t0)
        if h_total < 0:
            raise ValueError(f"EVVTModel.advance: t1 must be >= t0, got {t0!r}, {t1!r}")
        if h_total == 0.0:
            return
        uu = float(np.asarray(u, dtype=float).reshape(-1)[0])
        rpm = float(rpm)
        wr = 0.5 * rpm
        cam = self.cam_torque
        const_torque = cam.profile == 0.0 and cam.preload == 0.0
        n = 1 if const_torque else max(1, math.ceil(h_total / self.fine_step - 1e-9))
        h = h_total / n
        p, we, z, wt, th = self._x
        rng = self.phase_range
        p, we, z, wt, th = evvt_model_substeps(
            n, self._disc(h), uu, wr, const_torque, cam.mean, cam.n_cylinders,
            cam.friction, cam.profile, cam.preload, cam.lift_duration, cam.spacing,
            6.0 * rpm * h, rng is not None, rng[0] if rng else 0.0, rng[1] if rng else 0.0,
            p, we, z, wt, th)
        self._x = [p, we, z, wt, th]
        self._rpm = rpm

    def step_table(self, lengths: NDArray[np.float64]
                   ) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64],
                              NDArray[np.float64]]:
        """What :meth:`advance` uses over the intervals ``lengths`` (s, > 0), for the
        compiled engine of :mod:`vvtlab.simulation`: ``(index, n, h, coefficients)``;
        interval ``i`` takes ``n[index[i]]`` exact steps of ``h[index[i]]`` s with the
        25 coefficients ``coefficients[index[i]]`` (the very floats of this model's
        cache)."""
        ht = np.asarray(lengths, dtype=float)
        cam = self.cam_torque
        const_torque = cam.profile == 0.0 and cam.preload == 0.0
        uniq, index = np.unique(ht, return_inverse=True)
        ns = np.empty(uniq.size, dtype=np.int64)
        hs = np.empty(uniq.size)
        co = np.empty((uniq.size, 25))
        for j, h_total in enumerate(uniq.tolist()):
            n = 1 if const_torque else max(1, math.ceil(h_total / self.fine_step - 1e-9))
            ns[j], hs[j] = n, h_total / n
            co[j] = self._disc(h_total / n)
        return index.astype(np.int64).reshape(-1), ns, hs, co

    def kernel_state(self) -> dict[str, object]:
        """The model as the compiled engine runs it: the state ``[Φ, ω_e, z, ω_T, θ]``
        and the cam torque and stops (see :meth:`step_table`)."""
        cam, rng = self.cam_torque, self.phase_range
        return {"x": list(self._x),
                "params": [float(cam.profile == 0.0 and cam.preload == 0.0), cam.mean,
                           float(cam.n_cylinders), cam.friction, cam.profile, cam.preload,
                           cam.lift_duration, cam.spacing, float(rng is not None),
                           rng[0] if rng else 0.0, rng[1] if rng else 0.0]}

    def set_kernel_state(self, x: list[float], rpm: float) -> None:
        """Take back the state after a compiled run at engine speed ``rpm``."""
        self._x = [float(v) for v in x]
        self._rpm = float(rpm)

    def _continuous(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``x' = A x + B v``, ``x = (Φ, ω_e, z, ω_T)``, ``v = (u, ω_r, T_cam)``."""
        g, ke, km = self.kinematic_gain, self.ge_gain, self.gm_gain
        tau, a, s = self.time_constant, self.pi_zero, 1.0 if self._shaft else 0.0
        am = np.array([[0.0, g, 0.0, g],
                       [0.0, (-1.0 - ke) / tau, ke * a / tau, -ke * s / tau],
                       [0.0, -1.0, 0.0, -s],
                       [0.0, 0.0, 0.0, -1.0 / tau]])
        bm = np.array([[0.0, -g, 0.0],
                       [ke / tau, 0.0, 0.0],
                       [1.0, 0.0, 0.0],
                       [0.0, 0.0, km / tau]])
        return am, bm

    def _disc(self, h: float) -> tuple[float, ...]:
        key = round(h, 12)
        hit = self._cache.get(key)
        if hit is None:
            am, bm = self._continuous()
            m = np.zeros((7, 7))
            m[:4, :4] = am
            m[:4, 4:] = bm
            e = scipy.linalg.expm(m * key)
            ad, bd = e[:4, :4], e[:4, 4:]
            if len(self._cache) > 4096:
                self._cache.clear()
            hit = (*(float(ad[i, j]) for i in range(3) for j in range(4)), float(ad[3, 3]),
                   *(float(bd[i, j]) for i in range(4) for j in range(3)))
            self._cache[key] = hit
        return hit

    def phase(self) -> NDArray[np.float64]:
        """True cam phase now, shape (1,), °CA."""
        return np.array([self._x[0]])

    # -- extras -----------------------------------------------------------------
    def state(self) -> NDArray[np.float64]:
        """``[Φ °CA, ω_e rpm, z, ω_T rpm, crank angle °CA]`` (see Notes)."""
        return np.array(self._x)

    def motor_speed(self) -> float:
        """Current motor (carrier) speed, rpm."""
        return self._x[1] + self._x[3]


def _pair(value: object, name: str, func: str) -> tuple[float, float]:
    if not isinstance(value, (tuple, list, np.ndarray)) or len(value) != 2:
        raise ValueError(f"{func}: {name} must be a pair (low, high), got {value!r}")
    lo = _finite(value[0], name, func)
    hi = _finite(value[1], name, func)
    if lo >= hi:
        raise ValueError(f"{func}: {name} must satisfy low < high, got {value!r}")
    return lo, hi


def evvt_linear_model(*, with_torque_input: bool = False) -> control.StateSpace:
    """The EVVT design model (4.35) as a continuous ``control.StateSpace``.

    Parameters
    ----------
    with_torque_input : bool
        If True the model has two inputs ``[u - ω_r, T_cam]`` (rpm, N·m);
        otherwise only the speed-command deviation ``u - ω_r``.

    Returns
    -------
    control.StateSpace
        4 states, output Φ (°CA).  ``A``, ``B``, ``C`` exactly as printed in
        (4.35); the torque column is ``Dp = [0 0 0 1]ᵀ``.

    Notes
    -----
    ``x1`` is Φ/6, ``225 x2`` the governor-driven motor speed, ``x3`` the PI
    integral, ``-25 x4`` the cam-torque speed (``G_m = -25/(s+5)``)::

        A = [[0, 225, 0, -25], [0, -230, 0.1, 0], [0, -225, 0, 0], [0, 0, 0, -5]]
        B = [0, 1, 1, 0]ᵀ,  C = [6, 0, 0, 0]

    Examples
    --------
    >>> G = evvt_linear_model()
    >>> G.nstates, G.ninputs
    (4, 1)
    """
    a = np.array([[0.0, 225.0, 0.0, -25.0], [0.0, -230.0, 0.1, 0.0],
                  [0.0, -225.0, 0.0, 0.0], [0.0, 0.0, 0.0, -5.0]])
    b = np.array([[0.0], [1.0], [1.0], [0.0]])
    if with_torque_input:
        b = np.hstack([b, np.array([[0.0], [0.0], [0.0], [1.0]])])
    c = np.array([[6.0, 0.0, 0.0, 0.0]])
    d = np.zeros((1, b.shape[1]))
    inputs = ["u_rel", "T_cam"] if with_torque_input else ["u_rel"]
    return control.ss(a, b, c, d, inputs=inputs, outputs=["phase"],
                      states=["x1", "x2", "x3", "x4"])


class EVVTLinear:
    """The linear EVVT model (4.35) as a plant; command = motor speed (rpm).

    The model's input is the speed difference ``u - rpm/2`` (the ring turns
    at half engine speed); an optional constant cam torque ``torque`` (N·m)
    enters through ``Dp``.  Integrated exactly (matrix exponential, cached
    per interval length).

    Parameters
    ----------
    torque : float
        Constant cam torque on the disturbance channel, N·m; default 0.
    motor_speed_range : (float, float)
        Command saturation, rpm; default (0, 6000).

    Examples
    --------
    >>> p = EVVTLinear()
    >>> p.reset(rng=np.random.default_rng(0), rpm=2000.0)
    >>> p.advance(np.array([1000.0]), 0.0, 0.5, 2000.0)
    >>> float(p.phase()[0])
    0.0
    """

    n_inputs = 1
    n_outputs = 1

    def __init__(self, *, torque: float = 0.0,
                 motor_speed_range: tuple[float, float] = (0.0, 6000.0)) -> None:
        self.torque = _finite(torque, "torque", "EVVTLinear")
        lo, hi = _pair(motor_speed_range, "motor_speed_range", "EVVTLinear")
        self.input_limits = (np.array([lo]), np.array([hi]))
        g = evvt_linear_model(with_torque_input=True)
        self._a = np.asarray(g.A, dtype=float)
        self._b = np.asarray(g.B, dtype=float)
        self._c = np.asarray(g.C, dtype=float)[0]
        self._x = np.zeros(4)
        self._cache: dict[float, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}

    def reset(self, *, rng: np.random.Generator | None = None, rpm: float,
              phase: NDArray[np.float64] | None = None) -> None:
        """Zero deviation state; phase ``phase`` (°CA) if given, else 0."""
        _finite(rpm, "rpm", "EVVTLinear.reset", positive=True)
        self._x = np.zeros(4)
        if phase is not None:
            self._x[0] = float(np.asarray(phase, dtype=float).reshape(-1)[0]) / self._c[0]

    def advance(self, u: NDArray[np.float64], t0: float, t1: float, rpm: float) -> None:
        """Exact step over ``[t0, t1]`` with ``u`` (rpm) and ``rpm`` held."""
        h = round(float(t1) - float(t0), 12)
        if h < 0:
            raise ValueError(f"EVVTLinear.advance: t1 must be >= t0, got {t0!r}, {t1!r}")
        if h == 0.0:
            return
        ad, bd = self._propagator(h)
        v = np.array([float(np.asarray(u, dtype=float).reshape(-1)[0]) - 0.5 * float(rpm),
                      self.torque])
        self._x = ad @ self._x + bd @ v

    def _propagator(self, h: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(A_d, B_d)`` over an interval of ``h`` s (rounded to 1e-12 s; cached)."""
        if h not in self._cache:
            if len(self._cache) > 4096:
                self._cache.clear()
            m = np.zeros((6, 6))
            m[:4, :4] = self._a
            m[:4, 4:] = self._b
            e = scipy.linalg.expm(m * h)
            self._cache[h] = (e[:4, :4], e[:4, 4:])
        return self._cache[h]

    def propagator_table(self, lengths: NDArray[np.float64]
                         ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
        """``(index, A_d, B_d)``: the propagators :meth:`advance` applies over the
        intervals ``lengths`` (s, > 0), ``A_d[index[i]]`` ``(K, 4, 4)`` and
        ``B_d[index[i]]`` ``(K, 4, 2)`` (from its cache), for the compiled engine of
        :mod:`vvtlab.simulation`; the input is ``(u - rpm/2, torque)``."""
        uniq, index = np.unique(np.asarray(lengths, dtype=float), return_inverse=True)
        ads, bds = np.empty((uniq.size, 4, 4)), np.empty((uniq.size, 4, 2))
        for j, h in enumerate(uniq.tolist()):
            ads[j], bds[j] = self._propagator(round(h, 12))
        return index.astype(np.int64).reshape(-1), ads, bds

    def kernel_state(self) -> dict[str, object]:
        """The state, the output row and the constant torque (the compiled engine)."""
        return {"x": self._x.copy(), "c": self._c.copy(), "torque": self.torque}

    def set_kernel_state(self, x: NDArray[np.float64]) -> None:
        """Take back the state after a compiled run."""
        self._x = np.array(x, dtype=float)

    def phase(self) -> NDArray[np.float64]:
        """Cam phase, shape (1,), °CA."""
        return np.array([float(self._c @ self._x)])


def _make_evvt_model(*, rpm: float | None = None,
                     governor_feedback: GovernorFeedback = "shaft",
                     cam_torque: CamTorque | None = None,
                     phase_range: tuple[float, float] | None = None) -> EVVTModel:
    """Registry factory; ``rpm`` is accepted and ignored (speed enters at
    ``reset``/``advance``)."""
    del rpm
    return EVVTModel(governor_feedback=governor_feedback, cam_torque=cam_torque,
                     phase_range=phase_range)


def _make_evvt_linear(*, rpm: float | None = None, torque: float = 0.0) -> EVVTLinear:
    """Registry factory for (4.35); ``rpm`` is accepted and ignored."""
    del rpm
    return EVVTLinear(torque=torque)
