"""Generated numpy code: printing sympy expressions, writing the module, loading it, checking it.

Two modules of the package are generated from sympy derivations and
committed, so that run time never imports sympy: the symbolic kernels
(:mod:`linkage.symbolic._generated_kernels`, ``python -m linkage.symbolic``)
and the ride model's matrices (:mod:`linkage.ride._generated_model`,
``python -m linkage.ride``).  Both use this module:

* :func:`numpy_printer` prints expressions as plain numpy code;
* :func:`write_module` writes the text atomically;
* :func:`load_generated` imports the module at run time, and raises
  :class:`~linkage.errors.GeneratedCodeError` (one line) if it is missing or
  its names do not match the code that calls it -- never a silent fallback
  to sympy;
* :func:`check` tells whether the module on disk is fresh.

*Fresh* means that the generated functions give the numbers of the
expressions derived and lambdified now, on reference inputs (relative
tolerance :data:`RTOL`).  It is a comparison of numbers, not of text, so a
module generated with another sympy version (whose printer orders terms or
common sub-expressions differently) is still fresh, and a change of the
derivation is always caught.
"""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .errors import GeneratedCodeError
from .fileio import atomic_write_text

__all__ = ["RTOL", "numpy_printer", "write_module", "load_generated", "load_file", "compare", "Freshness",
           "check", "report"]

#: Relative tolerance of :func:`compare`, on the scale of each output over the reference inputs.
RTOL = 1e-9


def numpy_printer(*, products: bool = False) -> Any:
    """A sympy numpy printer that writes bare numpy names (``sqrt``, not ``numpy.sqrt``).

    Parameters
    ----------
    products : bool
        Write small integer and half-integer powers as products
        (``x*x*sqrt(x)`` for ``x**(5/2)``, ``1/(x*x)`` for ``x**-2``): no
        ``pow`` call in the innermost loops of the kernels.

    Returns
    -------
    sympy.printing.numpy.NumPyPrinter
    """
    from sympy.printing.numpy import NumPyPrinter

    settings = {"fully_qualified_modules": False, "inline": True, "allow_unknown_functions": False,
                "user_functions": {}}
    if not products:
        return NumPyPrinter(settings)

    class ProductPrinter(NumPyPrinter):
        def _print_Pow(self, expr, rational=False):
            b, e = expr.as_base_exp()
            if e.is_Rational and e.q in (1, 2) and 1 <= abs(e.p) <= 9 and not (e.q == 1 and abs(e.p) == 1):
                base = self.parenthesize(b, 1000)  # atoms after cse
                n = abs(e.p) // e.q if e.q == 1 else (abs(e.p) - 1) // 2
                factors = [base] * n + ([f"sqrt({self._print(b)})"] if e.q == 2 else [])
                prod = "*".join(factors)
                return f"(1/({prod}))" if e.p < 0 else f"({prod})"
            if e == -1:
                return f"(1/{self.parenthesize(b, 1000)})"
            return super()._print_Pow(expr, rational=rational)

    return ProductPrinter(settings)


def write_module(path: str | Path, source: str) -> Path:
    """Write the generated ``source`` to ``path`` atomically; returns the path."""
    return atomic_write_text(path, source)


def _mismatch(module: ModuleType, expected: Mapping[str, Any]) -> str | None:
    for attr, value in expected.items():
        if not hasattr(module, attr):
            return f"it has no {attr}"
        if getattr(module, attr) != value:
            return f"its {attr} differ from the code that calls it"
    return None


def load_generated(name: str, *, expected: Mapping[str, Any], command: str) -> ModuleType:
    """Import the generated module ``name`` for use at run time.

    Parameters
    ----------
    name : str
        Dotted module name.
    expected : mapping of str to object
        Module attributes (argument and output names) that must equal these.
    command : str
        The command that regenerates it (named in the error).

    Raises
    ------
    GeneratedCodeError
        If the module is missing or its names differ.
    """
    try:
        __import__(name)  # the import statement's path (so ``python -X importtime`` lists it)
        module = sys.modules[name]
    except ImportError:
        raise GeneratedCodeError(f"generated module {name} is missing: run {command} --regenerate") from None
    why = _mismatch(module, expected)
    if why:
        raise GeneratedCodeError(f"generated module {name} is stale ({why}): run {command} --regenerate")
    return module


def load_file(path: str | Path) -> ModuleType | None:
    """Execute the generated module at ``path`` as a fresh module object; None if there is no such file."""
    path = Path(path)
    if not path.is_file():
        return None
    spec = importlib.util.spec_from_file_location(f"_linkage_generated_{path.stem}", path)
    if spec is None or spec.loader is None:  # pragma: no cover - only for paths without a .py suffix
        return None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def compare(generated: Callable[..., Any], reference: Callable[..., Any], inputs: Sequence[Sequence[Any]], *,
            names: Sequence[str], rtol: float = RTOL) -> list[str]:
    """Where ``generated(*args)`` and ``reference(*args)`` differ, over every ``args`` of ``inputs``.

    Each call returns a sequence of outputs named ``names``.  An output
    agrees when NaN falls at the same places and elsewhere ``|a - b| <= rtol
    * max|b|`` (its scale over all the inputs).

    Returns
    -------
    list of str
        One line per output that differs (empty when they all agree).
    """
    got: dict[str, list[np.ndarray]] = {n: [] for n in names}
    want: dict[str, list[np.ndarray]] = {n: [] for n in names}
    with np.errstate(all="ignore"):
        for args in inputs:
            b = reference(*args)
            try:
                a = generated(*args)
            except Exception as exc:  # a module written for other arguments
                return [f"fails on the reference inputs ({type(exc).__name__}: {exc})"]
            if len(a) != len(names) or len(b) != len(names):
                return [f"returns {len(a)} outputs, the derivation {len(b)}, not {len(names)}"]
            for n, x, y in zip(names, a, b):
                try:
                    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
                except ValueError:
                    return [f"{n}: shape {np.shape(x)}, the derivation's {np.shape(y)}"]
                got[n].append(np.ravel(x))
                want[n].append(np.ravel(y))
    problems = []
    for n in names:
        x, y = np.concatenate(got[n]), np.concatenate(want[n])
        if x.shape != y.shape or not np.array_equal(np.isnan(x), np.isnan(y)):
            problems.append(f"{n}: undefined (NaN) at other inputs")
            continue
        ok = ~np.isnan(y)
        scale = float(np.max(np.abs(y[ok]), initial=0.0))
        err = float(np.max(np.abs(x[ok] - y[ok]), initial=0.0))
        if not err <= rtol * scale:
            problems.append(f"{n}: differs by {err:.3g} (scale {scale:.3g})")
    return problems


@dataclass(frozen=True)
class Freshness:
    """Whether a generated module matches its derivation.

    Attributes
    ----------
    path : Path
        The generated module.
    problems : tuple of str
        What differs; empty when fresh.
    """

    path: Path
    problems: tuple[str, ...]

    @property
    def fresh(self) -> bool:
        """True if nothing differs."""
        return not self.problems

    def __str__(self) -> str:
        if self.fresh:
            return f"{self.path.name} is up to date"
        return f"{self.path.name} is stale: " + "; ".join(self.problems)


def check(path: str | Path, *, expected: Mapping[str, Any],
          functions: Mapping[str, tuple[Callable[..., Any], Sequence[Sequence[Any]], Sequence[str]]]) -> Freshness:
    """Compare the generated module at ``path`` with its derivation.

    Parameters
    ----------
    path : str or Path
    expected : mapping of str to object
        Module attributes that must equal these (argument and output names).
    functions : mapping of str to (callable, inputs, output names)
        For each generated function, the reference (lambdified now), the
        reference inputs and the names of its outputs (see :func:`compare`).

    Returns
    -------
    Freshness
    """
    path = Path(path)
    module = load_file(path)
    if module is None:
        return Freshness(path, ("it is missing",))
    why = _mismatch(module, expected)
    if why:
        return Freshness(path, (why,))
    problems = []
    for name, (reference, inputs, names) in functions.items():
        fn = getattr(module, name, None)
        if fn is None:
            problems.append(f"it has no function {name}")
            continue
        problems += [f"{name} {p}" for p in compare(fn, reference, inputs, names=names)]
    return Freshness(path, tuple(problems))


def report(freshness: Freshness) -> int:
    """Print ``freshness``; the exit status of a ``--check`` command (0 if fresh, else 1)."""
    print(freshness)
    return 0 if freshness.fresh else 1
