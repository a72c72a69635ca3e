"""Time series storage at the control rate: preallocated columns, written once per control period."""
from __future__ import annotations

import numpy as np
import pandas as pd


class Recorder:
    """Columns of floats preallocated for ``n_rows`` samples (no per-step array growth), each row filled in
    place (:meth:`next_row`, :meth:`commit`).

    Parameters
    ----------
    columns : sequence of str
        Column names, fixed at construction.
    n_rows : int
        Capacity; :meth:`next_row` beyond it raises.
    """

    def __init__(self, columns, n_rows: int):
        self.columns = list(columns)
        if len(set(self.columns)) != len(self.columns):
            raise ValueError("Recorder: duplicate column names")
        self._index = {c: k for k, c in enumerate(self.columns)}
        self._data = np.full((int(n_rows), len(self.columns)), np.nan)
        self.n = 0

    def next_row(self) -> np.ndarray:
        """The next row to fill in place (a view of the storage, NaN until written); it counts as stored
        once :meth:`commit` is called, so a row abandoned half-filled never appears in :meth:`frame`."""
        if self.n >= self._data.shape[0]:
            raise IndexError(f"Recorder: capacity of {self._data.shape[0]} rows exceeded")
        return self._data[self.n]

    def commit(self) -> None:
        """Count the row :meth:`next_row` handed out as stored."""
        self.n += 1

    def frame(self) -> pd.DataFrame:
        """The rows stored so far as a DataFrame (a copy)."""
        return pd.DataFrame(self._data[: self.n].copy(), columns=self.columns)
