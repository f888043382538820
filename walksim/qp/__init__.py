"""Dense QP solvers shared by the MPC and the IK: a box solver for bound-only problems (``boxqp``),
the dedicated active-set solver of the fixed-feet QP (16) in Z (``fixedqp``), a dual active-set
solver for general constraints (``activeset``), and ``solve.Solver``, which checks every status
and falls back on proxsuite. They take a ``problem.QP`` and know nothing of walking."""
