"""Per-control-period records of a run.

The recorded columns live in one block, ``block[c, k, i]`` (column ``c``,
slot ``k``, train ``i``), so a compiled stepper writes a whole row with one
call; ``columns[name]`` are views of it. Writers ask :meth:`Recorder.slot`
for the slot of a control period (its row) and write there.
"""

from __future__ import annotations

import numpy as np

#: Columns recorded every control period, shape (rows, trains).
RECORDED = ("x", "v", "x_ref", "v_ref", "a_ref", "u", "f", "w", "r", "d", "e", "e_dot",
            "eps", "eps_dot", "x_plant", "a")


class Recorder:
    """Holds ``rows × n`` records for the recorded columns and the controller's signals.

    Parameters
    ----------
    rows : number of control periods in the run
    n : number of trains
    """

    def __init__(self, rows: int, n: int) -> None:
        self.rows, self.n = rows, n
        #: (columns, slots, trains): every column of :data:`RECORDED`, in that order
        self.block = np.empty((len(RECORDED), rows, n))
        #: column name -> index into :attr:`block`
        self.index = {c: k for k, c in enumerate(RECORDED)}
        self.columns = {c: self.block[k] for k, c in enumerate(RECORDED)}
        self.edges = np.empty((rows, n), dtype=np.int32)
        self.states: dict[str, np.ndarray] = {}
        #: further per-train columns some parts record (measurements, link states)
        self.extra: dict[str, np.ndarray] = {}

    def slot(self, row: int) -> int:
        """The slot of :attr:`block` (and of every column) where control period ``row`` is written."""
        return row

    def state_block(self, names: tuple[str, ...]) -> np.ndarray:
        """A (len(names), slots, trains) block for the controller's signals ``names``, registered in :attr:`states`."""
        block = np.full((len(names), self.rows, self.n), np.nan)
        for k, name in enumerate(names):
            self.states[name] = block[k]
        return block

    def states_row(self, row: int, states: dict[str, np.ndarray]) -> None:
        """Record the controller's internal signals (columns appear on first use)."""
        _write(self.states, self.rows, self.n, row, states)

    def extra_row(self, row: int, values: dict[str, np.ndarray]) -> None:
        """Record further per-train columns (columns appear on first use)."""
        _write(self.extra, self.rows, self.n, row, values)


def _write(store: dict[str, np.ndarray], rows: int, n: int, row: int, values: dict[str, np.ndarray]) -> None:
    for key, val in values.items():
        col = store.get(key)
        if col is None:
            col = store[key] = np.full((rows, n), np.nan)
        col[row] = val
