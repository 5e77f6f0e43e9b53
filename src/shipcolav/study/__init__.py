"""The grid of runs: its plan, the grid that trains what is missing (locally or on Dask) and its
command, the regeneration and probing of the similarity networks, the Imazu study's
runner, and ``verify`` (stored runs retrained and compared).

May import: every layer below: ``sim/``, ``cases/``, ``readings/``, ``runs/``, ``agent/``,
``analysis/``.
"""
