"""Built-in models, one file each, citing their source.

- `duffing_pendulum` (`models/duffing.py`): Brzeski et al. (2018), Eq. 7; the paper's
  ranges and cases are `models.duffing.PAPER_RANGES` and `models.duffing.CASES`.
- `driven_pendulum` (`models/pendulum.py`): the damped pendulum with constant torque,
  bSTAB's test case; ranges `models.pendulum.PAPER_RANGES`.
"""

from . import duffing as duffing
from . import pendulum as pendulum
from .duffing import duffing_pendulum as duffing_pendulum
from .pendulum import driven_pendulum as driven_pendulum

__all__ = ["driven_pendulum", "duffing", "duffing_pendulum", "pendulum"]
