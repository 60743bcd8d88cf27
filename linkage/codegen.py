"""Generated numpy code: printing sympy expressions, writing the module, checking it.

Two modules of the package are generated from sympy derivations and
committed, so that run time never imports sympy: the symbolic kernels
(:mod:`linkage.symbolic._generated_kernels`, ``python -m linkage.symbolic``)
and the ride model's matrices (:mod:`linkage.ride._generated_model`,
``python -m linkage.ride``).  Both use this module:

* :func:`numpy_printer` prints expressions as plain numpy code;
* :func:`write_module` writes the text atomically;
* :func:`report_freshness` tells whether the module on disk holds exactly
  the text generated now.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["numpy_printer", "write_module", "report_freshness"]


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
    from .fileio import atomic_write_text

    return atomic_write_text(path, source)


def report_freshness(path: Path, source: str) -> int:
    """Print whether the generated module at ``path`` holds exactly ``source``; 0 if so, else 1."""
    try:
        fresh = path.read_text(encoding="utf-8") == source
    except FileNotFoundError:
        fresh = False
    print(f"{path.name} is {'up to date' if fresh else 'stale'}")
    return 0 if fresh else 1
