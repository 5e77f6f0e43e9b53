"""Cases read from files and made by a generator: the TOML case-file loader with the entry point
of ``shipcolav/Custom-v0`` (``case_files``) and the seeded encounter generator (``generate``). The
paper's built-in cases stay with the simulator (``shipcolav.sim.cases``, ``shipcolav.sim.imazu``),
which opens no file: this layer reads a case file and hands ``sim/`` the checked description.

May import: ``sim/``.
"""
