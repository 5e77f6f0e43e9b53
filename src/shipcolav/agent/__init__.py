"""The learner: the paper's network, its bf16 engine, replay memory, transfer of layers,
checkpoints, Algorithm 1's moves and the training loop (the reference's and the template
reading's, in one module), and greedy evaluation.

May import: ``sim/``, ``cases/``, ``readings/``, ``runs/``.
"""
