"""What a run is made of before it runs: the network's layer table and the transfer
configurations (``architecture``), their labels, the readings of the paper's unknowns (the
``template`` reading's learner and cost in ``template``), the declaration of a command's options
(``options``), and the seeded encounter generator (``generate``).

May import: ``sim/``.
"""
