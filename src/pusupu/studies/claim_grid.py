"""A claim map laid out as a table of cells: the columns, the rows and their short labels.

Both claim-map figures read it: the sweep's whole map (:func:`pusupu.sweep.claim_map_figure`)
and the report's fixed slice (:func:`pusupu.report.claim_plots.claim_map_figure`); it lives with
the study so that neither presenter imports the other.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .claim_map import ClaimRow

#: Short labels of the settings a claim map varies.
SHORT = {"reading": "", "force_entry": "", "speed_scale": "speed x", "amplitude_scale": "ampl x",
         "sensor_bandwidth": "f_c ", "force_noise": "noise ", "sensor_bias": "bias ",
         "sensor_quantum": "q ", "friction_coulomb": "F_c ", "friction_viscous": "c_v ",
         "platform_mass_scale": "m_d x", "link_mass_scale": "m_L x"}
VALUE_LABELS = {"model-feedback": "(a) T-S fb", "model-reference": "(b) T-S ref",
                "feedforward": "with ff", "current": "no ff (c)"}
UNITS = {"sensor_bandwidth": " Hz", "force_noise": " N", "sensor_bias": " N", "sensor_quantum":
         " N", "friction_coulomb": " N", "friction_viscous": " Ns/m"}


def short_label(name: str, value: Any) -> str:
    """A compact label of one setting's value, e.g. ``"bias 5 N"`` or ``"(b) T-S reference"``."""
    if isinstance(value, str):
        return VALUE_LABELS.get(value, f"{name}={value}")
    if name == "sensor_bandwidth" and value == 0:
        return "ideal sensor"
    shown = f"{value:g}" if isinstance(value, float) else str(value)
    return f"{SHORT.get(name, name + '=')}{shown}{UNITS.get(name, '')}"


def default_col_axes(axes: Mapping[str, Sequence[Any]]) -> int:
    """How many leading axes make the columns (at least one).

    The most whose product of sizes stays at most max(8, 1.2 sqrt(points)), so that a map
    stays roughly square.
    """
    sizes = [len(v) for v in axes.values()]
    limit = max(8.0, 1.2 * math.sqrt(math.prod(sizes)))
    k, cols = 0, 1
    for n in sizes[:-1]:
        if cols * n > limit:
            break
        k, cols = k + 1, cols * n
    return max(k, 1)


@dataclass(frozen=True)
class ClaimGrid:
    """A claim map laid out as a table of cells (shared by the sweep's and the report's figure).

    Attributes:
        col_names: The settings whose value combinations make the columns.
        row_names: The settings whose value combinations make the rows.
        col_combos: The columns' value combinations.
        row_combos: The rows' value combinations.
        wins: Branches fuzzy-PI wins per cell (rows, cols); NaN where no point completed.
        gain: Mean (E_P - E_T) / E_P per cell (rows, cols).
        failed: Where a run diverged (rows, cols).
    """

    col_names: tuple[str, ...]
    row_names: tuple[str, ...]
    col_combos: tuple[tuple[Any, ...], ...]
    row_combos: tuple[tuple[Any, ...], ...]
    wins: np.ndarray
    gain: np.ndarray
    failed: np.ndarray

    def col_label(self, j: int, sep: str = "\n") -> str:
        """Label of column j (its settings' short labels joined by ``sep``)."""
        return sep.join(short_label(n, v) for n, v in zip(self.col_names, self.col_combos[j],
                                                          strict=True))

    def row_label(self, i: int) -> str:
        """Label of row i."""
        return ", ".join(short_label(n, v) for n, v in zip(self.row_names, self.row_combos[i],
                                                           strict=True))


def claim_grid(rows: Sequence[ClaimRow], axes: Mapping[str, Sequence[Any]],
               col_axes: int | None = None) -> ClaimGrid:
    """The cells of a claim map: columns the first axes (:func:`default_col_axes`), rows the rest.

    Args:
        rows: One row per grid point (any order; matched by their values).
        axes: The varied settings and their values.
        col_axes: How many leading axes make the columns (default :func:`default_col_axes`).
    """
    names = list(axes)
    k = default_col_axes(axes) if col_axes is None else col_axes
    k = min(k, max(len(names) - 1, 1))
    cols_n, rows_n = names[:k], names[k:]
    col_combos = list(itertools.product(*(axes[n] for n in cols_n)))
    row_combos = list(itertools.product(*(axes[n] for n in rows_n))) or [()]
    by_values = {r.values: r for r in rows}
    wins = np.full((len(row_combos), len(col_combos)), np.nan)
    gain = np.full_like(wins, np.nan)
    failed = np.zeros_like(wins, dtype=bool)
    for (i, rc), (j, cc) in itertools.product(enumerate(row_combos), enumerate(col_combos)):
        key = dict(zip(cols_n + rows_n, cc + rc, strict=True))
        r = by_values.get(tuple((n, key[n]) for n in names))
        if r is None:
            continue
        if r.ok:
            wins[i, j] = r.columns["fuzzy_wins"]
            gain[i, j] = r.columns["mean_gain"]
        else:
            failed[i, j] = True
    return ClaimGrid(col_names=tuple(cols_n), row_names=tuple(rows_n),
                     col_combos=tuple(col_combos), row_combos=tuple(row_combos), wins=wins,
                     gain=gain, failed=failed)
