"""The generated kernels at run time (numpy only: never imports sympy)."""

from __future__ import annotations

import functools
from types import MappingProxyType
from typing import Any, Callable, Mapping

import numpy as np

from ..codegen import load_generated
from .spec import DRIVE_PARAMETERS, KERNEL_OUTPUTS, PARAMETERS, split_kernel_name

__all__ = ["kernels", "call"]


@functools.cache
def kernels() -> Mapping[str, Callable[..., Any]]:
    """Every kernel by name (keys of :data:`~linkage.symbolic.KERNEL_OUTPUTS`), from the generated module.

    Each takes the stroke ``s`` and the parameters named in
    :data:`~linkage.symbolic.PARAMETERS` (then, for the anti-squat kernels,
    :data:`~linkage.symbolic.DRIVE_PARAMETERS`) as arrays that broadcast
    together, and returns the list of its outputs.

    Raises
    ------
    GeneratedCodeError
        If :mod:`linkage.symbolic._generated_kernels` is missing or was
        generated for other kernels (``python -m linkage.symbolic
        --regenerate`` rewrites it).
    """
    gen = load_generated("linkage.symbolic._generated_kernels", expected={"OUTPUTS": KERNEL_OUTPUTS},
                         command="python -m linkage.symbolic")
    return MappingProxyType({name: getattr(gen, name) for name in KERNEL_OUTPUTS})


def call(name: str, s, params: Mapping[str, Any], drive: Mapping[str, Any] | None = None) -> dict[str, np.ndarray]:
    """Kernel ``name`` at strokes ``s``: its outputs by name, broadcast to the common shape."""
    args = [params[n] for n in PARAMETERS[split_kernel_name(name)[0]]]
    if drive is not None:
        args += [drive[n] for n in DRIVE_PARAMETERS]
    with np.errstate(invalid="ignore", divide="ignore"):
        out = kernels()[name](s, *args)
    shape = np.broadcast_shapes(np.shape(s), *(np.shape(a) for a in args))
    return {k: np.broadcast_to(np.asarray(v, dtype=float), shape)
            for k, v in zip(KERNEL_OUTPUTS[name], out)}
