"""One MPC iteration of the paper: the constraints of a preview window (``window``), the cost (14)
(``objective``), the QP of each formulation (``qp``), the fused ``fixed`` iteration (``fused``),
and the weights and gains (``params``)."""
