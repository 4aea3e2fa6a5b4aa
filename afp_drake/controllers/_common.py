"""What every controller block shares: argument checks and named numeric parameters.

Gains and limits are Drake numeric parameters so that a notebook can change them in a
Context without rebuilding the diagram. Reading a parameter from pydrake costs
about 1 µs per call (per-call overhead dominates at these sizes), so each
block reads all of its parameters through one cache entry that depends only on the
parameters: it is recomputed when a parameter changes, not every step.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from types import SimpleNamespace

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import BasicVector, Context, LeafSystem, ValueProducer

from afp_drake.errors import AfpInputError

ArrayLike = float | Sequence[float] | np.ndarray

#: Whether blocks use their compiled kernels by default (afp_drake/controllers/kernels.py).
#: AFP_DRAKE_KERNELS=0 makes the plain-numpy reference the default: `make mutate` runs so,
#: since mutmut does not mutate decorated (compiled) functions, and the kernels are held
#: to the references by tests/controllers/test_kernels.py.
USE_KERNELS = os.environ.get("AFP_DRAKE_KERNELS", "1") != "0"


def as_vector(
    owner: str,
    name: str,
    value: ArrayLike,
    size: int | None = None,
    *,
    nonnegative: bool = False,
    positive: bool = False,
    allow_inf: bool = False,
) -> np.ndarray:
    """Returns `value` as a float vector of `size` (a scalar is broadcast), or raises.

    Raises AfpInputError naming `owner` and `name` when the value has the wrong shape, is
    not a number, is NaN (or infinite unless `allow_inf`), or has the wrong sign.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise AfpInputError(f"{owner}: {name} must be numbers, got {value!r}") from None
    if array.ndim == 0 and size is not None:
        array = np.full(size, float(array))
    square = array.ndim == 2 and array.shape[0] == array.shape[1]
    if square and (size is None or array.shape[0] == size):
        # A diagonal matrix is accepted where a per-axis vector is meant (diag(70, 70, …)).
        if np.count_nonzero(array - np.diag(np.diag(array))):
            raise AfpInputError(f"{owner}: {name} must be diagonal, got {array.tolist()}")
        array = np.diag(array).copy()
    if array.ndim != 1 or (size is not None and array.shape[0] != size) or array.size == 0:
        expected = f"{size} values (or one scalar)" if size is not None else "a non-empty vector"
        raise AfpInputError(f"{owner}: {name} must be {expected}, got shape {array.shape}")
    if np.isnan(array).any() or (not allow_inf and np.isinf(array).any()):
        finite = "not NaN" if allow_inf else "finite"
        raise AfpInputError(f"{owner}: {name} must be {finite}, got {array.tolist()}")
    if positive and (array <= 0).any():
        raise AfpInputError(f"{owner}: {name} must be > 0, got {array.tolist()}")
    if nonnegative and (array < 0).any():
        raise AfpInputError(f"{owner}: {name} must be >= 0, got {array.tolist()}")
    return array


def as_choice(owner: str, name: str, value: str, choices: Sequence[str]) -> str:
    """Returns `value` if it is one of `choices`, else raises AfpInputError."""
    if value not in choices:
        valid = ", ".join(repr(c) for c in choices)
        raise AfpInputError(f"{owner}: {name} must be one of {valid}, got {value!r}")
    return value


def as_time_step(owner: str, time_step: float) -> float:
    """Returns the sample period t_s in seconds if it is a finite positive number."""
    return float(as_vector(owner, "time_step", time_step, 1, positive=True)[0])


def as_selection(owner: str, name: str, value: ArrayLike, size: int) -> np.ndarray:
    """A 0/1 diagonal (vector or diagonal matrix) of `size`, e.g. S_task = diag(0,0,1,0,0,0)."""
    array = as_vector(owner, name, value, size)
    if not np.isin(array, (0.0, 1.0)).all():
        raise AfpInputError(f"{owner}: {name} entries must be 0 or 1, got {array.tolist()}")
    return array


class ParameterizedSystem(LeafSystem):
    """A LeafSystem whose gains are named numeric parameters, read through one cache entry.

    Subclasses call `_declare_parameter(name, default)` for each parameter, then
    `_declare_parameter_cache()` once; in their calc and update callbacks,
    `self._params(context)` returns a namespace with one read-only numpy vector per
    parameter (`p.kp`, `p.ki`, ...). Users change a parameter with `set_parameter`.
    """

    def __init__(self) -> None:
        super().__init__()
        self._parameter_indices: dict[str, int] = {}
        self._parameter_cache = None

    # --- declaration (constructor only) -----------------------------------------------
    def _declare_parameter(self, name: str, default: np.ndarray) -> int:
        index = self.DeclareNumericParameter(BasicVector(np.asarray(default, dtype=float)))
        self._parameter_indices[name] = index
        return index

    def _declare_parameter_cache(self) -> None:
        self._parameter_cache = self.DeclareCacheEntry(
            description="parameters as numpy vectors",
            value_producer=ValueProducer(
                allocate=lambda: Value[object](None), calc=self._calc_parameter_namespace
            ),
            prerequisites_of_calc={self.all_parameters_ticket()},
        )

    def _calc_parameter_namespace(self, context: Context, value) -> None:
        namespace = SimpleNamespace()
        for name, index in self._parameter_indices.items():
            array = np.array(context.get_numeric_parameter(index).get_value())
            array.flags.writeable = False
            setattr(namespace, name, array)
        self._prepare_parameters(namespace)
        value.set_value(namespace)

    def _prepare_parameters(self, p: SimpleNamespace) -> None:
        """Hook: add quantities derived from the parameters (computed once per change)."""

    def _params(self, context: Context) -> SimpleNamespace:
        return self._parameter_cache.Eval(context)

    # --- public ----------------------------------------------------------------------
    def parameter_names(self) -> tuple[str, ...]:
        """The names accepted by `get_parameter` and `set_parameter`."""
        return tuple(self._parameter_indices)

    def get_parameter(self, context: Context, name: str) -> np.ndarray:
        """A copy of numeric parameter `name` in `context` (this system's or the root's)."""
        index = self._parameter_index(name)
        own = self._own_context(context)
        return np.array(own.get_numeric_parameter(index).get_value())

    def set_parameter(self, context: Context, name: str, value: ArrayLike) -> None:
        """Writes numeric parameter `name` into `context` (this system's or the root's).

        A scalar is broadcast to the parameter's size. The checks of the constructor are not
        repeated except for size and finiteness: a notebook may try unusual values.
        """
        index = self._parameter_index(name)
        own = self._own_context(context)
        size = own.get_numeric_parameter(index).size()
        array = as_vector(type(self).__name__, name, value, size, allow_inf=True)
        own.get_mutable_numeric_parameter(index).SetFromVector(array)

    # --- helpers ---------------------------------------------------------------------
    def _parameter_index(self, name: str) -> int:
        if name not in self._parameter_indices:
            valid = ", ".join(self._parameter_indices)
            raise AfpInputError(
                f"{type(self).__name__}: unknown parameter {name!r}; valid: {valid}"
            )
        return self._parameter_indices[name]

    def _own_context(self, context: Context) -> Context:
        """Accepts this system's own Context or the root Context of a diagram holding it."""
        try:
            self.ValidateContext(context)
        except RuntimeError:
            return self.GetMyMutableContextFromRoot(context)
        return context


def joint_damping(model) -> np.ndarray:
    """D, a MultibodyPlant's viscous joint damping, in its velocity order (N·m·s/rad)."""
    d = np.zeros(model.num_velocities())
    for index in model.GetJointIndices():
        joint = model.get_joint(index)
        if joint.num_velocities():
            start = joint.velocity_start()
            d[start : start + joint.num_velocities()] = joint.default_damping_vector()
    return d
