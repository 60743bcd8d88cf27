"""The kinematics core: topology and dyad plan, the solver, and the axle and instant-centre curves.

:mod:`linkage.kinematics.topology` finds the bodies, joints and the order in
which closed-form dyads place every point; :mod:`linkage.kinematics.solver`
solves positions and exact velocities over the stroke (one geometry or a
batch) into the results of :mod:`linkage.kinematics.solution`;
:mod:`linkage.kinematics.assembly` gives the strokes that decide whether
a mechanism assembles over the whole stroke;
:mod:`linkage.kinematics.rotation` turns a shock stroke into a driver angle
for rotation-driven plans; :mod:`linkage.kinematics.axle` and
:mod:`linkage.kinematics.instant_centre` turn them into wheel travel,
leverage ratio and the instant centre.
"""

from .solution import BatchSolution, Solution
from .solver import solve, solve_batch, stroke_grid

__all__ = ["BatchSolution", "Solution", "solve", "solve_batch", "stroke_grid"]
