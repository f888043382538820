"""The paper: the sampled pendulum, the reference footsteps and their timeline, the footstep
bookkeeping of the receding horizon, and the linear MPC of Dimitrov, Paolillo and Wieber (``mpc``).

Pure planning: nothing here knows about a plant, MuJoCo or Pinocchio. Imports only ``walksim.qp``.
"""
