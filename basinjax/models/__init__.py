"""Built-in models, one file each, citing their source.

- `duffing_pendulum` (`models/duffing.py`): Brzeski et al. (2018), Eq. 7; the paper's
  ranges and cases are `models.duffing.PAPER_RANGES` and `models.duffing.CASES`.
- `church_bell` (`models/bell.py`): Section 4, an impact (hybrid) model; ranges
  `models.bell.PAPER_RANGES`.
- `driven_pendulum` (`models/pendulum.py`): the damped pendulum with constant torque,
  bSTAB's test case; ranges `models.pendulum.PAPER_RANGES`.
"""

from . import bell as bell
from . import duffing as duffing
from . import pendulum as pendulum
from .bell import church_bell as church_bell
from .duffing import duffing_pendulum as duffing_pendulum
from .pendulum import driven_pendulum as driven_pendulum

__all__ = ["bell", "church_bell", "driven_pendulum", "duffing", "duffing_pendulum", "pendulum"]
