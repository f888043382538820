"""What a user runs: the command line (``cli``), the regression table (``check``), push sweeps
(``sweep``) and rerun recordings (``recording``), all on top of ``walksim.simulate``."""
