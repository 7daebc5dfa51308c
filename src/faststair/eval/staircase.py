"""The layout of `faststair eval`'s staircase, which the rollouts build and the report explains.

One square patch, ``SIZE_M`` on a side, with a flat frame ``BORDER_M`` wide. Its flights are
concentric squares around a central platform ``PLATFORM_WIDTH_M`` wide (a pit, for ``--direction
up``): they lead from ``PLATFORM_WIDTH_M / 2`` to ``EDGE_M`` from the centre, in max(|x|, |y|).
A robot whose base gets ``EDGE_M`` from the centre has crossed.
"""

SIZE_M = 12.0
BORDER_M = 1.0
PLATFORM_WIDTH_M = 2.0
EDGE_M = SIZE_M / 2 - BORDER_M
