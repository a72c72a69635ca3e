"""Time series storage at the control rate: preallocated columns, written once per control period."""
from __future__ import annotations

import numpy as np
import pandas as pd


class Recorder:
    """Columns of floats preallocated for ``n_rows`` samples (no per-step array growth).

    Parameters
    ----------
    columns : sequence of str
        Column names, fixed at construction.
    n_rows : int
        Capacity; :meth:`append` beyond it raises.
    """

    def __init__(self, columns, n_rows: int):
        self.columns = list(columns)
        if len(set(self.columns)) != len(self.columns):
            raise ValueError("Recorder: duplicate column names")
        self._index = {c: k for k, c in enumerate(self.columns)}
        self._data = np.full((int(n_rows), len(self.columns)), np.nan)
        self.n = 0

    def append(self, values: dict) -> None:
        """Store one row; missing columns stay NaN, unknown names raise KeyError."""
        if self.n >= self._data.shape[0]:
            raise IndexError(f"Recorder: capacity of {self._data.shape[0]} rows exceeded")
        row = self._data[self.n]
        for k, v in values.items():
            row[self._index[k]] = v
        self.n += 1

    def frame(self) -> pd.DataFrame:
        """The rows stored so far as a DataFrame (a copy)."""
        return pd.DataFrame(self._data[: self.n].copy(), columns=self.columns)
