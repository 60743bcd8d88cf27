"""numba for linkage's compiled kernels (the ``fast`` extra), imported and set up once.

Every compiled module imports numba from here (``from .._jit import numba``)
before it defines a kernel, so that the code-generation setting below is in
place before numba builds its code generator.
"""

from __future__ import annotations

from typing import Any

from .settings import wants_default

try:
    import numba
except ImportError as exc:  # pragma: no cover - depends on the environment
    from .errors import UsageError

    raise UsageError('LINKAGE_KERNEL=numba needs numba: pip install -e ".[fast]"') from exc

__all__ = ["numba", "wide_vectors"]


def _wide_vectors() -> bool:
    """Let LLVM vectorise numba's loops with 512-bit vectors on a CPU with AVX-512.

    LLVM's tuning for AVX-512 CPUs prefers 256-bit vectors (older parts
    clock down on wide instructions).  The dyad kernels are bound by the
    divide and square-root unit, where 512-bit vectors are faster (5-10 %
    off the compiled kernel's time on this project's benchmark machine).
    Division and square root are correctly rounded at any width, and numba
    does not reorder floating-point arithmetic without ``fastmath``, so every
    number is the same bit for bit.

    The setting is numba's own ``NUMBA_CPU_FEATURES`` (the host's features,
    less ``prefer-256-bit``), for all numba code the process compiles
    afterwards.  It is left alone with ``LINKAGE_VECTORS=default``, where the
    user set ``NUMBA_CPU_NAME`` or ``NUMBA_CPU_FEATURES``, where numba has
    built its code generator already (it is built once, at the first
    ``njit``), and on CPUs without AVX-512.

    Returns
    -------
    bool
        True if numba was set to prefer wide vectors.
    """
    if wants_default("LINKAGE_VECTORS"):
        return False
    cfg: Any = numba.config  # (its settings are made at run time)
    if cfg.CPU_NAME is not None or cfg.CPU_FEATURES is not None:
        return False
    try:
        from numba.core.registry import cpu_target

        if "_toplevel_target_context" in vars(cpu_target):  # numba's code generator exists: too late
            return False
        import llvmlite.binding as ll

        features = ll.get_host_cpu_features().flatten()
    except Exception:  # pragma: no cover - another numba or llvmlite: keep its defaults
        return False
    if "+avx512f" not in features.split(","):
        return False
    cfg.CPU_FEATURES = features + ",-prefer-256-bit"
    return True


#: Whether numba was set to prefer 512-bit vectors when linkage first imported it (see :func:`_wide_vectors`).
wide_vectors = _wide_vectors()
