"""The compiled batch path: numba kernels of the whole closed loop (models, RK4 with the
actuator limits, the four laws, the feasible reference and the frame logic), selected with
:class:`Engine`. Importing this package does not import numba: :func:`engine.simulator` does,
when the compiled engine is asked for.
"""
