"""Numbers from outside must be numbers physics can use: the one mechanism.

- `FiniteModel`: the base of every config and file model (scenarios, the world, the planner
  and its critics, policy options, bench and sweep configs, ...). Its float fields, nested
  tuples and lists included, reject NaN and inf (YAML's `.nan`, `.inf`, a `--set` value
  "nan"); pydantic's error ("Input should be a finite number") is folded into one line naming
  the file and the field by `vlm_social_nav.io.format_validation_error`.
- A field where inf would be meaningful ("no limit") would opt out with
  `Field(allow_inf_nan=True)` and say so in its description; none does today (a missing limit
  is `None`).
- `finite_number`, `finite_array`: the same rule for arguments of the public API (numpy
  scalars and 0-d arrays are numbers); the ValueError names the argument and the field.

This module imports nothing else of vlm_social_nav.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np
from pydantic import BaseModel, ConfigDict


class FiniteModel(BaseModel):
    """A pydantic model whose float fields accept finite numbers only (see the module doc)."""

    model_config = ConfigDict(allow_inf_nan=False)


def finite_number(value: Any, name: str, limit: float | None = None) -> float:
    """`value` as a float: a Python or numpy number or a 0-d array, finite (and within
    +-`limit` when given); ValueError naming `name` otherwise (booleans are not numbers)."""
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value.item()
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}: expected a finite number, got {type(value).__name__}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{name}: expected a finite number, got {number}")
    if limit is not None and abs(number) > limit:
        raise ValueError(f"{name}: expected a number in [-{limit:g}, {limit:g}], got {number:g}")
    return number


def finite_array(
    value: Any,
    name: str,
    shape: tuple[int | None, ...] | None = None,
    limit: float | None = None,
) -> np.ndarray:
    """`value` as a float64 array of `shape` (None: any length there), all finite (and within
    +-`limit` when given); ValueError naming `name`, the expected shape or the first bad index
    otherwise."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name}: expected an array of numbers, got {type(value).__name__}"
        ) from None
    if shape is not None and (
        array.ndim != len(shape)
        or any(
            want is not None and got != want for got, want in zip(array.shape, shape, strict=True)
        )
    ):
        wanted = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name}: expected shape {wanted}, got {array.shape}")
    bad = ~np.isfinite(array)
    if bad.any():
        index = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{name}{_at(index)}: expected a finite number, got {array[index]}")
    if limit is not None and array.size and np.abs(array).max() > limit:
        index = tuple(int(i) for i in np.argwhere(np.abs(array) > limit)[0])
        raise ValueError(
            f"{name}{_at(index)}: expected a number in [-{limit:g}, {limit:g}], "
            f"got {array[index]:g}"
        )
    return array


def _at(index: tuple[int, ...]) -> str:
    return f"[{', '.join(map(str, index))}]" if index else ""
