"""The identification step's settings and the workbench's per-bench defaults.

Plain values only (no web framework, no library calls): the session
(:mod:`vvtlab.app._session`), the library calls (:mod:`vvtlab.app._backend`)
and the page (:mod:`vvtlab.app._ui`) all read them from here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from vvtlab._validate import check_integer

__all__ = ["METHODS", "PI_DEFAULTS", "SETUPS", "IdentifySettings"]

Setup = Literal["open-loop", "controller", "compensator", "general"]
SETUPS: tuple[str, ...] = ("open-loop", "controller", "compensator", "general")
Method = Literal["auto", "prbs", "white", "general"]
METHODS: tuple[str, ...] = ("auto", "prbs", "white", "general")

#: PI gains (kp V/°CA, ki V/(°CA·s)) offered for a record of a known virtual bench.
#: ``hydraulic-bench``: the thesis's tuned bench baseline (3.28), 0.2 + 0.1/s.
#: ``hil``: the HIL model (3.25) has a DC gain of 1 °CA/V, about 45 times less than
#: the hydraulic bench, so (3.28) barely moves it (3 of 10 °CA after 3 s); 0.5 + 10/s
#: reaches a 10 °CA step in about 0.2 s without overshoot on the example record
#: (tests/test_app.py checks it on the virtual bench).
PI_DEFAULTS: dict[str, tuple[float, float]] = {
    "hil": (0.5, 10.0),
    "hydraulic-bench": (0.2, 0.1),
}



@dataclass(frozen=True)
class IdentifySettings:
    """What the identification step needs; mirrors ``vvtlab identify``'s options.

    Attributes
    ----------
    input, output : str
        Channel names (the output may be an event channel; its sample times
        are then passed as ``output_times``).
    markov : int
        Number of Markov parameters ``q``.
    order : int
        Model order ``n``.
    setup : str
        ``"open-loop"``, ``"controller"``, ``"compensator"`` or ``"general"``.
    controller : str or None
        Controller spec as the CLI takes it (``"P:0.5"``, ``"PI:0.2,0.1"``), read by
        :func:`vvtlab.design.parse_controller`.
    prbs_order : int or None
        PRBS order ``n`` of the excitation, if known.
    method : str
        Markov estimator (``"auto"``, ``"prbs"``, ``"white"``, ``"general"``).
    """

    input: str
    output: str
    markov: int
    order: int
    setup: str = "open-loop"
    controller: str | None = None
    prbs_order: int | None = None
    method: str = "auto"

    @property
    def inputs(self) -> tuple[str, ...]:
        """Input channel names (``input`` is ``"r"`` or ``"r1,r2"`` as for the CLI)."""
        return tuple(c.strip() for c in self.input.split(",") if c.strip())

    def __post_init__(self) -> None:
        for name in ("markov", "order"):
            check_integer(getattr(self, name), name, lo=1)
        if self.order >= self.markov:
            raise ValueError(f"order must be below the number of Markov parameters "
                             f"({self.markov}), got {self.order}")
        if self.setup not in SETUPS:
            raise ValueError(f"setup must be one of {SETUPS}, got {self.setup!r}")
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        ins = self.inputs
        if self.setup == "general" and len(ins) != 2:
            raise ValueError("input: the 'general' setup needs the two excitations r1 and r2 "
                             f"(two input channels), got {list(ins)}")
        if self.setup != "general" and len(ins) != 1:
            raise ValueError(f"input: the {self.setup!r} setup takes one input channel, "
                             f"got {list(ins)}")
        if self.setup != "open-loop" and not self.controller:
            raise ValueError(f"controller: the {self.setup!r} setup needs the controller "
                             "used in the experiment (e.g. P:0.5 or PI:0.2,0.1)")

