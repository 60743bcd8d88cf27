"""Names shared by the derivations, the generated kernels and the adapter (no sympy, no numpy)."""

from __future__ import annotations

from ..errors import UsageError

__all__ = ["PARAMETERS", "DRIVE_PARAMETERS", "KERNEL_OUTPUTS", "split_kernel_name"]

#: Kernel argument names after ``s``, per model.
PARAMETERS = {
    "single_pivot": ("L_0", "x_A", "y_A", "x_F", "y_F", "r_AE", "r_AP", "delta_P", "sigma_1"),
    "four_bar": ("L_0", "x_A", "y_A", "x_D", "y_D", "x_F", "y_F", "r_AE", "r_AB", "delta_B", "r_BC", "r_CD",
                 "p_u", "p_v", "sigma_1", "sigma_2"),
}
#: Extra arguments of the anti-squat kernels (drivetrain, wheels, mass; level attitude).
DRIVE_PARAMETERS = ("r_ring", "r_cog", "R_w", "x_W", "y_G")

#: Outputs of each kernel, in order.
KERNEL_OUTPUTS = {
    "single_pivot_kinematics": ("x_E", "y_E", "x_P", "y_P", "ic_x", "ic_y", "ic_w", "leverage_ratio", "disc_1"),
    "single_pivot_assembly": ("disc_1",),
    "single_pivot_anti_squat": ("anti_squat",),
    "four_bar_kinematics": ("x_E", "y_E", "x_B", "y_B", "x_C", "y_C", "x_P", "y_P", "ic_x", "ic_y", "ic_w",
                            "leverage_ratio", "disc_1", "disc_2"),
    "four_bar_assembly": ("disc_1", "disc_2"),
    "four_bar_anti_squat": ("anti_squat",),
}


def split_kernel_name(name: str) -> tuple[str, str]:
    """``(model, kind)`` of a kernel name: ``"four_bar_assembly"`` -> ``("four_bar", "assembly")``.

    Raises
    ------
    UsageError
        If ``name`` is not a key of :data:`KERNEL_OUTPUTS`.
    """
    if name in KERNEL_OUTPUTS:
        for model_name in PARAMETERS:
            if name.startswith(model_name + "_"):
                return model_name, name[len(model_name) + 1:]
    raise UsageError(f"unknown kernel {name!r} (choose from {', '.join(KERNEL_OUTPUTS)})")
