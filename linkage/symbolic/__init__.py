"""Symbolic single pivot and four-bar: loop closure, IC, leverage ratio, anti-squat.

The two classic layouts are derived once with sympy, in closed form in the
shock stroke ``s``, and turned into numpy kernels (``lambdify(..., cse=True)``)
that broadcast over strokes and over batches of geometries.

* :func:`single_pivot` / :func:`four_bar` -- the derivations, as
  :class:`Model` objects holding the sympy symbols and expressions
  (``model.latex()`` gives LaTeX for a notebook's ``display(Math(...))``).
* :func:`kernels` -- the numpy kernels (the generated module
  :mod:`linkage.symbolic._generated_kernels`, so that using them never
  imports sympy; ``python -m linkage.symbolic --regenerate`` rewrites it,
  ``--check`` tells whether it still gives the numbers of the derivation).
* :func:`evaluate` -- adapter: a :class:`~linkage.bike.Bike` whose topology
  is a single pivot or a four-bar -> axle path, IC, leverage ratio and
  anti-squat (level attitude) at strokes ``s``.
* :func:`four_bar_batch` -- positions, IC and leverage ratio for a batch of
  four-bar geometries x strokes (the benchmark hook).

Notation (mm, radians, BB origin, x forward, y up).  Single pivot: frame
pivot ``A``, shock eye ``F`` on the frame and ``E`` on the swingarm, axle
``P`` on the swingarm.  Four-bar ``ABCD``: frame pivots ``A`` (of the driven
link, the one carrying shock eye ``E``) and ``D`` (of the other frame-pinned
link), moving joints ``B`` (driven link-coupler) and ``C`` (other
link-coupler), axle ``P`` on the coupler ``BC``.  ``L = L_0 - s`` is the shock
length; ``sigma_1``, ``sigma_2`` (+-1) pick the assembly branch drawn in the
bike file.

Modules: :mod:`~linkage.symbolic.derive` (the sympy models),
:mod:`~linkage.symbolic.generate` (code generation and its freshness check),
:mod:`~linkage.symbolic.runtime` (the generated kernels),
:mod:`~linkage.symbolic.adapter` (bike -> kernel parameters),
:mod:`~linkage.symbolic.evaluation` and :mod:`~linkage.symbolic.batch`
(results), :mod:`~linkage.symbolic.cli` (the command).

Importing this package does not import sympy; deriving (:func:`single_pivot`,
:func:`four_bar`, :func:`lambdified`, :func:`generate_source`) does.
"""

from __future__ import annotations

from .adapter import Topology, drive_parameters, parameters, topology
from .batch import FourBarBatch, four_bar_batch
from .cli import main
from .derive import Model, four_bar, single_pivot
from .evaluation import SymbolicCurves, evaluate
from .generate import generate_source, lambdified, regenerate
from .runtime import kernels
from .spec import DRIVE_PARAMETERS, KERNEL_OUTPUTS, PARAMETERS

__all__ = ["Model", "single_pivot", "four_bar", "kernels", "lambdified", "generate_source", "regenerate",
           "Topology", "topology", "parameters", "drive_parameters", "SymbolicCurves", "evaluate", "FourBarBatch",
           "four_bar_batch", "KERNEL_OUTPUTS", "PARAMETERS", "DRIVE_PARAMETERS", "main"]
