"""The one exception type for bad user input.

Every check of a file, a config field or a value raises `AfpInputError` with a message
that names the file/field/value and says what would be valid; the CLI prints it as one
line on stderr and exits non-zero.
"""

import numpy as np


class AfpInputError(ValueError):
    """Bad user input: a file, a configuration field or a value that cannot be used."""


def check_vector(name: str, value, n: int | None = None, nonnegative=False, positive=False):
    """`value` as a 1-D float array of `n` finite values (≥ 0, > 0 if asked), or one
    AfpInputError naming the field `name`."""
    a = np.asarray(value, dtype=float)
    if a.ndim != 1 or (n is not None and a.size != n):
        want = f"{n} values" if n is not None else "a list of numbers"
        raise AfpInputError(f"{name} = {np.atleast_1d(a).tolist()} must be {want}")
    if not np.isfinite(a).all():
        raise AfpInputError(f"{name} = {a.tolist()} must be finite")
    if nonnegative and (a < 0).any():
        raise AfpInputError(f"{name} = {a.tolist()} must be ≥ 0 (gains cannot be negative)")
    if positive and (a <= 0).any():
        raise AfpInputError(f"{name} = {a.tolist()} must be > 0")
    return a
