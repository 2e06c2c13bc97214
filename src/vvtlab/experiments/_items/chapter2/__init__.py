"""Reproduction items of thesis chapter 2 (closed-loop identification framework);
registered on import, one module per checklist group.

Every experiment is noise free at 5 ms with amplitude-1 inverse PRBS and the
settings of thesis Table 2-4 (see :mod:`._common`).
"""

from vvtlab.experiments._items.chapter2 import open_loop, prbs_order, setups
from vvtlab.experiments._items.chapter2 import phase_and_approach as phase_and_approach

__all__ = ["open_loop", "prbs_order", "setups"]
